"""Dataset recording for the plugin's env types."""

from .recording import expert_actor, random_actor, read_recording_info, record_dataset

__all__ = ["expert_actor", "random_actor", "read_recording_info", "record_dataset"]
