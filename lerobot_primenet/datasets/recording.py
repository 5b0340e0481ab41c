"""Record rollouts of the plugin's env types into a local LeRobotDataset v3.

What is recorded is exactly what the policy will see at evaluation time, in the layout of the env
type's task (:meth:`lerobot_primenet.tasks.Task.recording`): for ``mujoco_pomdp`` the POMDP observation
(``observation.state``), for ``urban_driving`` one grayscale frame per step (``observation.images.top``;
the frame history is stacked at load time), and the action taken. The env settings used (task, POMDP
mode, noise) are written to ``meta/primenet_recording.json`` beside the dataset, so a dataset recorded in
one POMDP mode is never mistaken for another (:func:`read_recording_info`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.io_utils import load_stats, write_stats
from lerobot.envs import EnvConfig
from tqdm import tqdm

from ..tasks import get_task

RECORDING_INFO = "meta/primenet_recording.json"

# actor(observation, info, rng) -> action; `info["true_observation"]` carries the clean state.
Actor = Callable[[np.ndarray, dict, np.random.Generator], np.ndarray]


def random_actor(action_low: np.ndarray, action_high: np.ndarray) -> Actor:
    """Uniform random actions; the cheapest demonstrator for smoke tests and the tiny demo."""
    return lambda obs, info, rng: rng.uniform(action_low, action_high).astype(np.float32)


def expert_actor(expert) -> Actor:
    """A privileged expert: it acts on the true, fully observed state, whatever the POMDP mode."""
    return lambda obs, info, rng: expert(info["true_observation"])


@dataclass
class DARTNoise:
    """Perturbation of the *executed* action (DART, Laskey et al. 2017); the recorded label stays clean.

    ``fraction`` = 1 perturbs every step with N(0, std^2) (the MuJoCo setting); ``fraction`` < 1
    perturbs that share of the steps in bursts of ``burst_steps`` (inclusive range) consecutive steps,
    so the demonstrations show recoveries from real excursions (the driving setting: 10%).
    """

    std: float = 0.0
    fraction: float = 1.0
    burst_steps: tuple[int, int] = (2, 6)

    def __post_init__(self) -> None:
        if self.std < 0 or not 0.0 < self.fraction <= 1.0:
            raise ValueError(
                f"DART noise needs std >= 0 and 0 < fraction <= 1, got {self.std}, {self.fraction}."
            )
        self._left = 0

    def reset(self) -> None:
        self._left = 0

    def __call__(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self.std == 0:
            return action
        if self.fraction < 1.0:
            if self._left == 0:
                lo, hi = self.burst_steps
                start = self.fraction / ((lo + hi) / 2 * (1.0 - self.fraction))  # stationary share = fraction
                if rng.random() >= start:
                    return action
                self._left = int(rng.integers(lo, hi + 1))
            self._left -= 1
        return action + rng.normal(0.0, self.std, action.shape)

    def describe(self) -> dict:
        return {"std": self.std, "fraction": self.fraction, "burst_steps": list(self.burst_steps)}


class NonFiniteFrameError(ValueError):
    """A frame to be recorded holds NaN or inf."""


def checked_frame(frame: dict, episode: int, frame_index: int) -> dict:
    """``frame`` unchanged if every numeric entry is finite; else an error naming the key, the episode and
    the frame index, so that no NaN reaches a dataset (and from there a policy's action)."""
    for key, value in frame.items():
        array = np.asarray(value) if not isinstance(value, str) else None
        if array is not None and array.dtype.kind == "f" and not np.isfinite(array).all():
            raise NonFiniteFrameError(
                f"Episode {episode}, frame {frame_index}: `{key}` holds NaN or inf; nothing was recorded for it."
            )
    return frame


def record_dataset(
    env_cfg: EnvConfig,
    actor: Actor | None,
    repo_id: str,
    root: str | Path,
    num_frames: int,
    seed: int = 0,
    actor_name: str = "random",
    action_noise_std: float = 0.0,
    action_noise_fraction: float = 1.0,
    use_videos: bool = False,
) -> LeRobotDataset:
    """Roll out ``actor`` in ``env_cfg`` until ``num_frames`` transitions are recorded.

    ``action_noise_std`` > 0 perturbs the *executed* action (:class:`DARTNoise`; every step, or the
    share ``action_noise_fraction`` of steps in bursts) while the recorded label stays the actor's
    clean action, so the data covers the states a slightly-off learner reaches.

    Episode ``i`` is reset with seed ``seed + i``; the last episode is cut at ``num_frames``. ``root``
    must not exist yet: a recording never overwrites a dataset. Returns the dataset reopened from disk.
    """
    root = Path(root)
    if root.exists():
        raise FileExistsError(f"{root} already exists; choose a new dataset root (nothing was overwritten).")
    if num_frames <= 0:
        raise ValueError(f"num_frames must be positive, got {num_frames}.")
    noise = DARTNoise(action_noise_std, action_noise_fraction)
    rec = get_task(env_cfg).recording(env_cfg, use_videos)
    env = rec.env
    if actor is None:
        actor = random_actor(env.action_space.low, env.action_space.high)
    dataset = LeRobotDataset.create(
        repo_id=repo_id, fps=env_cfg.fps, features=rec.features, root=root, use_videos=use_videos
    )
    rng = np.random.default_rng(seed)
    recorded, episode = 0, 0
    with tqdm(total=num_frames, desc=f"recording {repo_id}", unit="frame") as progress:
        while recorded < num_frames:
            obs, info = env.reset(seed=seed + episode)
            noise.reset()
            done, step = False, 0
            while not done and recorded < num_frames:
                action = np.asarray(actor(rec.actor_input(obs), info, rng), dtype=np.float32)
                frame = {**rec.to_frame(obs, info), "action": action, "task": rec.task}
                dataset.add_frame(checked_frame(frame, episode, step))
                step += 1
                executed = np.clip(noise(action, rng), env.action_space.low, env.action_space.high)
                obs, _, terminated, truncated, info = env.step(executed.astype(np.float32))
                done = terminated or truncated
                recorded += 1
                progress.update()
            dataset.save_episode()
            episode += 1
    dataset.finalize()
    env.close()
    _single_channel_image_stats(root, rec.features)
    info = {
        "env_type": env_cfg.type,
        **rec.settings,
        "observation": "as seen by the policy (POMDP applied at recording time)",
        "actor": actor_name,
        "dart_action_noise_std": action_noise_std,
        "dart_action_noise": noise.describe(),
        "seed": seed,
        "num_frames": recorded,
        "num_episodes": episode,
    }
    (root / RECORDING_INFO).write_text(json.dumps(info, indent=2))
    return LeRobotDataset(repo_id, root=root)  # reopened read-only, with its episode index loaded


@contextmanager
def appending_to(repo_id: str, root: str | Path) -> Iterator[LeRobotDataset]:
    """A recorded dataset opened to add episodes (DAgger's aggregation); finalised on exit.

    LeRobot aggregates each new episode's image stats, computed on 3 channels, with the stored ones,
    which :func:`record_dataset` narrowed to 1 for grayscale frames: they are widened back to 3 equal
    channels while writing and narrowed again afterwards.
    """
    dataset = LeRobotDataset.resume(repo_id, root=root)
    for key in _grayscale_keys(dataset.meta.features):
        for name, value in (dataset.meta.stats or {}).get(key, {}).items():
            if value.ndim == 3 and value.shape[0] == 1:
                dataset.meta.stats[key][name] = np.repeat(value, 3, axis=0)
    try:
        yield dataset
    finally:
        dataset.finalize()
        _single_channel_image_stats(Path(root), dataset.meta.features)


def _grayscale_keys(features: dict) -> list[str]:
    return [k for k, f in features.items() if f["dtype"] in ("image", "video") and f["shape"][-1] == 1]


def _single_channel_image_stats(root: Path, features: dict) -> None:
    """LeRobot computes image stats on frames converted to RGB, i.e. (3, 1, 1) even for grayscale; a
    (1, H, W) frame normalised with them would broadcast to 3 channels. The 3 channels of a grayscale
    frame are equal, so keep the first."""
    gray = _grayscale_keys(features)
    if not gray:
        return
    stats = load_stats(root)
    for key in gray:
        for name, value in stats.get(key, {}).items():
            if value.ndim == 3 and value.shape[0] == 3:
                stats[key][name] = value[:1]
    write_stats(stats, root)


def read_recording_info(root: str | Path) -> dict:
    """The env settings a dataset was recorded with (raises if it was not recorded by this plugin)."""
    path = Path(root) / RECORDING_INFO
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: {root} was not recorded by lerobot_primenet.")
    return json.loads(path.read_text())
