"""The env types' tasks (:class:`~lerobot_primenet.tasks.base.Task`): what the recorder, DAgger,
evaluation and sweeps need from an env type, looked up by :func:`get_task`. A new env type registers
its task from its own module, imported here."""

from . import metaworld, mujoco_pomdp, urban_driving  # noqa: F401  (each registers its task)
from .base import TASKS, RecordingEnv, Task, get_task, make_env, register_task

__all__ = ["TASKS", "RecordingEnv", "Task", "get_task", "make_env", "register_task"]
