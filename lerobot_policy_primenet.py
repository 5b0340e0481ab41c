"""Entry point for LeRobot's plugin discovery.

LeRobot imports the module named exactly like every installed distribution whose name starts with
``lerobot_policy_``. Importing :mod:`lerobot_primenet` registers the ``primenet`` policy type, its
processor steps and the ``mujoco_pomdp`` env type, so ``lerobot-train --policy.type=primenet`` and
``lerobot-eval --policy.path=...`` work with no extra flag.
"""

import lerobot_primenet  # noqa: F401
