"""Shared fixtures. Everything runs offline on data the tests make themselves."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

os.environ["HF_HUB_OFFLINE"] = "1"
os.environ.setdefault("HF_LEROBOT_HOME", tempfile.mkdtemp(prefix="lerobot_home_"))
os.environ.setdefault("MUJOCO_GL", "egl")
# diffusers, which `lerobot.policies` imports, imports flax and jax in every process when they are installed
# (the experts-jax extra); nothing here uses them, and every CLI subprocess would pay for the import.
os.environ.setdefault("USE_FLAX", "0")
# pytest-xdist runs a worker per core; torch's default of a thread per core in every worker and in every
# CLI subprocess they start would oversubscribe the machine (and spin idle threads).
os.environ.setdefault("OMP_NUM_THREADS", "1")

import random  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402


@pytest.fixture(autouse=True)
def seeded():
    """Every test starts from the same random state, whatever ran before it on its xdist worker."""
    random.seed(0)
    np.random.seed(0)
    torch.manual_seed(0)


HOPPER_OBS_DIM, HOPPER_ACTION_DIM, HOPPER_FPS = 11, 3, 125


def make_dataset(
    root: Path,
    n_episodes: int = 3,
    episode_length: int = 30,
    obs_dim: int = HOPPER_OBS_DIM,
    action_dim: int = HOPPER_ACTION_DIM,
    image_shape: tuple[int, int, int] | None = None,
    with_state: bool = True,
    fps: int = HOPPER_FPS,
    seed: int = 0,
):
    """A tiny LeRobotDataset v3 made with ``LeRobotDataset.create`` (no import of the plugin).

    States are a smooth function of time plus noise, so consecutive frames differ and history
    windows are distinguishable; images (H, W, C) are random uint8.
    """
    from lerobot.datasets import LeRobotDataset

    features = {"action": {"dtype": "float32", "shape": (action_dim,), "names": None}}
    if with_state:
        features["observation.state"] = {"dtype": "float32", "shape": (obs_dim,), "names": None}
    else:
        features["observation.velocity"] = {"dtype": "float32", "shape": (obs_dim,), "names": None}
    if image_shape is not None:
        features["observation.image"] = {
            "dtype": "image",
            "shape": image_shape,
            "names": ["height", "width", "channels"],
        }
    dataset = LeRobotDataset.create(
        repo_id="test/tiny", fps=fps, features=features, root=root, use_videos=False
    )
    rng = np.random.default_rng(seed)
    for _ in range(n_episodes):
        phase = rng.uniform(0, 6.28, obs_dim)
        for t in range(episode_length):
            state = (np.sin(0.2 * t + phase) + 0.05 * rng.standard_normal(obs_dim)).astype(np.float32)
            frame = {"action": np.tanh(state[:action_dim] * 2).astype(np.float32), "task": "tiny"}
            frame["observation.state" if with_state else "observation.velocity"] = state
            if image_shape is not None:
                frame["observation.image"] = rng.integers(0, 256, image_shape, dtype=np.uint8)
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()
    return dataset


@pytest.fixture(scope="session")
def state_dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("datasets") / "state")


@pytest.fixture(scope="session")
def hopper_pomdp_dataset(tmp_path_factory):
    """Demonstrations recorded in the Hopper noisy-velocity POMDP env type (random demonstrator)."""
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv

    root = tmp_path_factory.mktemp("pomdp") / "dataset"
    record_dataset(
        MujocoPOMDPEnv(task="Hopper-v5", pomdp="noisy_velocity", episode_length=20),
        None,
        "test/tiny",
        root,
        60,
        seed=0,
    )
    return root


@pytest.fixture(scope="session")
def image_dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("datasets") / "image", image_shape=(40, 40, 3), n_episodes=2)
