"""What every env type gives the plugin's tools (recorder, DAgger, evaluation, sweeps): a :class:`Task`.

An env type is a LeRobot ``EnvConfig`` (``--env.type=<type>``) whose gym id builds the env through
``gym.make(env_cfg.gym_id, **env_cfg.gym_kwargs)``. Its task says how a rollout becomes dataset frames,
which privileged expert labels it, which env variants an evaluation covers (e.g. traffic levels) and which
metrics beyond return and success it reports. The tools look the task up by the config's type and hold no
env-type branches, so a new env type is one module with its config, its gym registration and one
:func:`register_task`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import gymnasium as gym
import numpy as np
from lerobot.envs import EnvConfig

if TYPE_CHECKING:
    import torch


@dataclass
class RecordingEnv:
    """What a recorder needs from an env type: the env, the dataset features and the frame layout
    (shared by the recorder and DAgger's aggregation, so both write the same frames)."""

    env: gym.Env
    features: dict
    to_frame: Callable[[dict, dict], dict]  # (observation, info) -> dataset frame
    actor_input: Callable[[dict], np.ndarray]  # observation -> what a (non-privileged) actor sees
    task: str  # the dataset's task string
    settings: dict  # the env settings written beside the dataset (meta/primenet_recording.json)


class Task:
    """The interface of one env type (``env_type`` = its ``EnvConfig`` type name)."""

    env_type: str = ""
    # the fields of a sweep's benchmark (``bench.config.Benchmark``) and method (``Method``) that are fields
    # of this env type's config; a benchmark's ``env_options`` and a method's ``env_overrides`` add to them
    benchmark_fields: ClassVar[tuple[str, ...]] = ()
    method_fields: ClassVar[tuple[str, ...]] = ()
    # what one evaluation suite and one episode are called in a report ("traffic level", "routes"), and
    # the metrics its per-suite table shows (key -> (header, decimals)); the first is a suite's headline
    suite_label: ClassVar[str] = ""
    episode_label: ClassVar[str] = "episodes"
    suite_metrics: ClassVar[dict[str, tuple[str, int]]] = {}
    # keyword arguments of ``diagnostics.run_diagnostics`` for this env type's datasets
    diagnostics_options: ClassVar[dict] = {}
    # the perception probe's targets (``probe_targets``) that the copycat shortcut reads off motion between
    # frames; the rest are the causes of the expert's action (the previous action is always a shortcut)
    probe_shortcuts: ClassVar[tuple[str, ...]] = ()

    def recording(self, env_cfg: EnvConfig, use_videos: bool = False) -> RecordingEnv:
        """The env of ``env_cfg`` (no rendering) with the dataset layout its rollouts are recorded in."""
        raise NotImplementedError

    def expert(self, env_cfg: EnvConfig, name: str = "shipped") -> Callable[[np.ndarray], np.ndarray]:
        """The privileged expert ``name`` (``"shipped"``: the env's default), acting on
        ``info["true_observation"]``."""
        raise NotImplementedError

    def config(self, **fields) -> EnvConfig:
        """The env type's config with these fields (the rest at their defaults)."""
        return EnvConfig.get_choice_class(self.env_type)(**fields)

    def demonstration_env(self, env_cfg: EnvConfig) -> EnvConfig:
        """``env_cfg`` as a sweep records its demonstrations (and DAgger rolls out) in (default: unchanged)."""
        return env_cfg

    def evaluation_env(self, env_cfg: EnvConfig) -> EnvConfig:
        """``env_cfg`` as a sweep evaluates its runs in (default: unchanged)."""
        return env_cfg

    def default_frames(self, env_cfg: EnvConfig) -> int:
        """Demonstration transitions a recording takes when none are asked for."""
        return 10_000

    def demonstration_noise(self, env_cfg: EnvConfig) -> tuple[float, float]:
        """(std, share of noisy steps) of the DART noise on a recording's executed actions by default."""
        return 0.0, 1.0

    def evaluation_suites(self, env_cfg: EnvConfig) -> dict[str, EnvConfig]:
        """The env variants an evaluation scores separately, by name; one (``""``) by default."""
        return {"": env_cfg}

    def for_policy(self, env_cfg: EnvConfig, policy_config) -> EnvConfig:
        """``env_cfg`` in the observation layout a trained policy reads (default: unchanged)."""
        return env_cfg

    def episode_metrics(self, env: gym.vector.VectorEnv, n_episodes: int) -> dict:
        """Metrics beyond return and success over the ``n_episodes`` just evaluated in ``env``."""
        return {}

    def suite_metric(self, summary: dict, key: str) -> float:
        """Metric ``key`` (of ``suite_metrics``) of one suite's evaluation summary."""
        return summary[key]

    def probe_targets(self, expert_state: torch.Tensor) -> dict[str, torch.Tensor]:
        """What the perception probe (``bench.perception_probe``) predicts from the frames, by name: (N, k)
        columns computed from a recording's privileged ``expert.state`` (N, D)."""
        raise NotImplementedError(
            f"{self.env_type} recordings have no privileged state for the perception probe to predict."
        )

    def setting(self, env_cfg: EnvConfig, suites: list[str]) -> tuple[str, str]:
        """(scene, observation) of a benchmark in ``env_cfg`` scored over ``suites``, as a results page's
        settings table names them (default: the suites, and no observation note)."""
        return ", ".join(suites), ""


def make_env(env_cfg: EnvConfig, render_mode: str | None = None) -> gym.Env:
    """One env of ``env_cfg``, built as ``lerobot-eval`` builds its envs: ``gym.make`` on the config's
    gym id and keyword arguments."""
    return gym.make(env_cfg.gym_id, disable_env_checker=True, render_mode=render_mode, **env_cfg.gym_kwargs)


TASKS: dict[str, Task] = {}


def register_task(task: Task) -> Task:
    """Make ``task`` the one of its env type; its ``EnvConfig`` must be registered with LeRobot."""
    if task.env_type not in EnvConfig.get_known_choices():
        raise ValueError(
            f"No EnvConfig is registered as {task.env_type!r}: decorate the env's config with "
            f"@EnvConfig.register_subclass({task.env_type!r})."
        )
    TASKS[task.env_type] = task
    return task


def get_task(env: str | EnvConfig) -> Task:
    """The task of an env type (its name or a config of it), naming the known types otherwise."""
    env_type = env if isinstance(env, str) else env.type
    try:
        return TASKS[env_type]
    except KeyError:
        raise KeyError(f"No task is registered for env type {env_type!r}; known: {sorted(TASKS)}.") from None
