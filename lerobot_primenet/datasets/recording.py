"""Record rollouts of the ``mujoco_pomdp`` env type into a local LeRobotDataset v3.

What is recorded is exactly what the policy will see at evaluation time: the env type's POMDP
observation (``observation.state``) and the action taken. The env settings used (task, POMDP mode,
noise) are written to ``meta/primenet_recording.json`` beside the dataset, so a dataset recorded in
one POMDP mode is never mistaken for another (:func:`read_recording_info`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDataset
from tqdm import tqdm

from ..envs import MujocoPOMDPEnv, make_mujoco_pomdp_env
from ..envs.mujoco_pomdp import OBSERVATION_KEYS

RECORDING_INFO = "meta/primenet_recording.json"

# actor(observation, info, rng) -> action; `info["true_observation"]` carries the clean state.
Actor = Callable[[np.ndarray, dict, np.random.Generator], np.ndarray]


def random_actor(action_low: np.ndarray, action_high: np.ndarray) -> Actor:
    """Uniform random actions; the cheapest demonstrator for smoke tests and the tiny demo."""
    return lambda obs, info, rng: rng.uniform(action_low, action_high).astype(np.float32)


def expert_actor(expert) -> Actor:
    """A privileged expert: it acts on the true, fully observed state, whatever the POMDP mode."""
    return lambda obs, info, rng: expert(info["true_observation"])


def record_dataset(
    env_cfg: MujocoPOMDPEnv,
    actor: Actor | None,
    repo_id: str,
    root: str | Path,
    num_frames: int,
    seed: int = 0,
    actor_name: str = "random",
    action_noise_std: float = 0.0,
) -> LeRobotDataset:
    """Roll out ``actor`` in ``env_cfg`` until ``num_frames`` transitions are recorded.

    ``action_noise_std`` > 0 perturbs the *executed* action with Gaussian noise (DART, Laskey et al.
    2017) while the recorded label stays the actor's clean action, so the data covers the states a
    slightly-off learner reaches.

    Episode ``i`` is reset with seed ``seed + i``; the last episode is cut at ``num_frames``. ``root``
    must not exist yet: a recording never overwrites a dataset. Returns the dataset reopened from disk.
    """
    root = Path(root)
    if root.exists():
        raise FileExistsError(f"{root} already exists; choose a new dataset root (nothing was overwritten).")
    if num_frames <= 0:
        raise ValueError(f"num_frames must be positive, got {num_frames}.")
    env = make_mujoco_pomdp_env(
        env_cfg.task,
        pomdp=env_cfg.pomdp,
        velocity_noise_std=env_cfg.velocity_noise_std,
        episode_length=env_cfg.episode_length,
        render_mode=None,
        observation_keys=tuple(env_cfg.observation_keys),
    )
    env_key = env.observation_keys[0]
    obs_dim = env.observation_space[env_key].shape[0]
    action_dim = env.action_space.shape[0]
    if actor is None:
        actor = random_actor(env.action_space.low, env.action_space.high)
    names = [f"obs_{i}" for i in range(obs_dim)]
    features = {
        OBSERVATION_KEYS[k]: {"dtype": "float32", "shape": (obs_dim,), "names": names}
        for k in env.observation_keys
    }
    features["action"] = {
        "dtype": "float32",
        "shape": (action_dim,),
        "names": [f"act_{i}" for i in range(action_dim)],
    }
    dataset = LeRobotDataset.create(
        repo_id=repo_id, fps=env_cfg.fps, features=features, root=root, use_videos=False
    )
    task = f"{env_cfg.task} ({env_cfg.pomdp})"
    rng = np.random.default_rng(seed)
    recorded, episode = 0, 0
    with tqdm(total=num_frames, desc=f"recording {repo_id}", unit="frame") as progress:
        while recorded < num_frames:
            obs, info = env.reset(seed=seed + episode)
            done = False
            while not done and recorded < num_frames:
                action = np.asarray(actor(obs[env_key], info, rng), dtype=np.float32)
                frame = {OBSERVATION_KEYS[k]: obs[k] for k in env.observation_keys}
                dataset.add_frame({**frame, "action": action, "task": task})
                executed = action
                if action_noise_std > 0:
                    noise = rng.normal(0.0, action_noise_std, action.shape)
                    executed = np.clip(action + noise, env.action_space.low, env.action_space.high)
                obs, _, terminated, truncated, info = env.step(executed.astype(np.float32))
                done = terminated or truncated
                recorded += 1
                progress.update()
            dataset.save_episode()
            episode += 1
    dataset.finalize()
    env.close()
    info = {
        "env_type": env_cfg.type,
        "task": env_cfg.task,
        "pomdp": env_cfg.pomdp,
        "velocity_noise_std": env_cfg.velocity_noise_std,
        "observation_keys": list(env.observation_keys),
        "observation": "as seen by the policy (POMDP applied at recording time)",
        "actor": actor_name,
        "dart_action_noise_std": action_noise_std,
        "seed": seed,
        "num_frames": recorded,
        "num_episodes": episode,
    }
    (root / RECORDING_INFO).write_text(json.dumps(info, indent=2))
    return LeRobotDataset(repo_id, root=root)  # reopened read-only, with its episode index loaded


def read_recording_info(root: str | Path) -> dict:
    """The env settings a dataset was recorded with (raises if it was not recorded by this plugin)."""
    path = Path(root) / RECORDING_INFO
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: {root} was not recorded by lerobot_primenet.")
    return json.loads(path.read_text())
