"""Dataset recording for the plugin's env types."""

from .recording import read_recording_info, record_dataset, random_actor

__all__ = ["random_actor", "read_recording_info", "record_dataset"]
