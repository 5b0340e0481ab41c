"""Pre/post-processors shared by the plugin's policies, and the step that splits the history into
k(x) and x.

Design (why the split lives here and how train and eval stay identical):

* At training time LeRobotDataset returns every observation with a time axis,
  ``observation.state: (B, T, D)``, oldest frame first, padded at episode start with copies of the
  first frame. :class:`PrimeNetKeyInputProcessorStep` (the last step of the preprocessor) validates
  the window and adds the key input next to it: ``key_input.observation.state: (B, K, D)``.
* At ``lerobot-eval`` time the env gives one frame, ``(B, D)``. The step validates its shape and lets it
  through; :meth:`HistoryPolicyMixin.select_action` appends it to a per-episode queue (padded like
  LeRobotDataset), stacks the queue into the very same ``(B, T, D)`` window and calls
  :func:`add_key_input` -- the function the step itself applies -- so the model receives byte-identical
  inputs in both cases (``tests/test_train_eval_parity.py`` replays an episode to prove it).

The step is registered, so it is saved in ``policy_preprocessor.json`` with its configuration (history
length, key frame positions, expected feature shapes) and rebuilt when a checkpoint is loaded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    ObservationProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStepRegistry,
    make_default_policy_processor_steps,
    make_policy_processor_pipelines,
)

from .configuration_history import HistoryBCConfig

KEY_INPUT_PREFIX = "key_input."
KEY_INPUT_STEP_NAME = "primenet_key_input"
OBSERVATION_CHECK_STEP_NAME = "primenet_observation_check"


def key_input_name(feature_key: str) -> str:
    """Batch key under which k(x) of ``feature_key`` travels, e.g. ``key_input.observation.state``."""
    return KEY_INPUT_PREFIX + feature_key


def add_key_input(observation: dict[str, Any], feature_keys: list[str], key_frame_indices: list[int]) -> dict:
    """Return a copy of ``observation`` with k(x) added for every history window in ``feature_keys``.

    ``observation[key]`` is a history window (B, T, ...); k(x) is ``window[:, key_frame_indices]``,
    shape (B, K, ...). This is the single definition of k(x), used at training (by the processor step)
    and at inference (by the policy, on its stacked history queue).
    """
    out = dict(observation)
    index = torch.as_tensor(key_frame_indices)
    for key in feature_keys:
        window = observation[key]
        out[key_input_name(key)] = window.index_select(1, index.to(window.device))
    return out


class NonFiniteInputError(ValueError):
    """An observation holds NaN or inf: a policy given it would act on garbage."""


def check_finite(observation: dict[str, Any], keys) -> None:
    """Raise :class:`NonFiniteInputError` naming the first feature with a NaN or inf, and where."""
    for key in keys:
        value = observation[key]
        # A float sum is finite only if every term is, and one reduction costs a fraction of an elementwise
        # test on an image batch; a sum that overflows on finite values falls through to the exact test.
        if not value.is_floating_point() or bool(torch.isfinite(value.sum())):
            continue
        finite = torch.isfinite(value)
        if not bool(finite.all()):
            bad = (~finite).nonzero()[0].tolist()
            raise NonFiniteInputError(
                f"Input `{key}` holds {int((~finite).sum())} non-finite values (NaN or inf), the first at "
                f"index {bad} of shape {tuple(value.shape)}; a policy refuses to act on them."
            )


def history_windows(
    observation: dict[str, Any], feature_shapes: dict[str, list[int]], n_obs_steps: int
) -> list[str]:
    """Validate the observation features and return those that carry a history window.

    Each feature must be either one frame (B, *shape) -- inference -- or a window (B, n_obs_steps, *shape)
    -- training; all features must agree. Anything else raises an error naming the feature.
    """
    windows = []
    for key, shape in feature_shapes.items():
        shape = tuple(shape)
        if key not in observation:
            raise KeyError(f"Input `{key}` is missing from the observation (got keys {sorted(observation)}).")
        value = observation[key]
        if not isinstance(value, torch.Tensor):
            raise TypeError(f"Input `{key}` must be a torch.Tensor, got {type(value).__name__}.")
        dims = ", ".join(map(str, shape))
        if tuple(value.shape[-len(shape) :]) != shape or value.ndim not in (len(shape) + 1, len(shape) + 2):
            raise ValueError(
                f"Input `{key}` has shape {tuple(value.shape)}; expected (batch, {dims}) for one frame "
                f"or (batch, {n_obs_steps}, {dims}) for a history window."
            )
        if value.ndim == len(shape) + 2:
            if value.shape[1] != n_obs_steps:
                raise ValueError(
                    f"Input `{key}` has a history of {value.shape[1]} frames; the policy was configured "
                    f"with n_obs_steps={n_obs_steps} (check the dataset's delta_timestamps)."
                )
            windows.append(key)
    if windows and len(windows) != len(feature_shapes):
        raise ValueError(
            f"Observation features {windows} carry a history axis but "
            f"{sorted(set(feature_shapes) - set(windows))} do not; all must agree."
        )
    return windows


@dataclass
class _PrimeNetObservationStep(ObservationProcessorStep):
    """Common configuration of the plugin's processor steps (JSON-serialisable, saved with the checkpoint).

    Attributes:
        n_obs_steps: history length T every window must have.
        key_frame_indices: positions on the time axis (0 = oldest) that form k(x); [T-1] is k(x) = x_t.
        feature_shapes: per-frame shape of every observation feature the policy reads.
    """

    n_obs_steps: int = 2
    key_frame_indices: list[int] = field(default_factory=lambda: [1])
    feature_shapes: dict[str, list[int]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.key_frame_indices = [int(i) for i in self.key_frame_indices]
        self.feature_shapes = {k: [int(d) for d in v] for k, v in self.feature_shapes.items()}
        if any(not 0 <= i < self.n_obs_steps for i in self.key_frame_indices):
            raise ValueError(
                f"key_frame_indices {self.key_frame_indices} must lie in [0, n_obs_steps={self.n_obs_steps})."
            )

    def get_config(self) -> dict[str, Any]:
        return {
            "n_obs_steps": self.n_obs_steps,
            "key_frame_indices": list(self.key_frame_indices),
            "feature_shapes": {k: list(v) for k, v in self.feature_shapes.items()},
        }

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        """The key input is a view of existing features; the declared per-frame features do not change."""
        return features


@ProcessorStepRegistry.register(name=OBSERVATION_CHECK_STEP_NAME)
@dataclass
class PrimeNetObservationCheckProcessorStep(_PrimeNetObservationStep):
    """First plugin step (before normalisation): rejects missing features, wrong shapes, wrong history
    lengths and non-finite values with an error that names the feature, instead of a shape error deep
    inside or a NaN action."""

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        history_windows(observation, self.feature_shapes, self.n_obs_steps)
        check_finite(observation, self.feature_shapes)
        return observation


@ProcessorStepRegistry.register(name=KEY_INPUT_STEP_NAME)
@dataclass
class PrimeNetKeyInputProcessorStep(_PrimeNetObservationStep):
    """Last plugin step (after normalisation): adds k(x) next to every history window.

    Single frames (inference) pass through; the policy's history queue builds the window and applies
    the same :func:`add_key_input`.
    """

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        windows = history_windows(observation, self.feature_shapes, self.n_obs_steps)
        return add_key_input(observation, windows, self.key_frame_indices) if windows else observation


def _step_kwargs(config: HistoryBCConfig) -> dict[str, Any]:
    return {
        "n_obs_steps": config.n_obs_steps,
        "key_frame_indices": config.key_frame_indices,
        "feature_shapes": {k: list(ft.shape) for k, ft in config.observation_features.items()},
    }


def make_history_pre_post_processors(
    config: HistoryBCConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Preprocessor: rename -> add batch dim -> observation check -> device -> normalize -> key input. Postprocessor: unnormalize the action -> cpu.

    The check comes before normalisation so that a bad input fails with an error naming the feature;
    the key-input step comes last so that k(x) is cut from the already normalised history.
    """
    steps = make_default_policy_processor_steps(config, dataset_stats)
    return make_policy_processor_pipelines(
        input_steps=[
            steps.rename_observations,
            steps.add_batch_dim,
            PrimeNetObservationCheckProcessorStep(**_step_kwargs(config)),
            steps.to_device,
            steps.normalize,
            PrimeNetKeyInputProcessorStep(**_step_kwargs(config)),
        ],
        output_steps=[steps.unnormalize, steps.to_cpu],
    )
