"""Configuration of the PrimeNet policy (Wen et al., "Fighting Fire with Fire: Avoiding DNN Shortcuts
through Priming", ICML 2022).

PrimeNet has two modules trained jointly with the behavioral-cloning loss:

* the priming module ``g`` sees only the key input ``k(x)`` (by default the most recent frame ``x_t``)
  and predicts a coarse action ``zeta = g(k(x))``;
* the main module ``f`` sees the full observation history ``x`` plus ``stop_gradient(zeta)`` and
  predicts the final action ``f(x, zeta)``.

The loss is ``l(f(x, zeta), y) + priming_loss_weight * l(g(k(x)), y)``.

Every option the paper ablates (appendix D, table 5) is a config value here, so an ablation is a
``--policy.<field>=<value>`` flag, not a different policy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.utils.constants import OBS_STATE

KEY_INPUT_CHOICES = ("last_frame", "last_k_frames")
MODULE_INPUT_CHOICES = ("key", "history")
FUSION_CHOICES = ("late", "middle", "early")
ZETA_CHOICES = ("output", "early_feature", "late_feature")
TRAINING_MODE_CHOICES = ("joint", "two_stage")
LOSS_CHOICES = ("mse", "l1")


def check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    """Raise a ValueError that names the option, the bad value and the allowed values."""
    if value not in choices:
        raise ValueError(f"Unknown value {value!r} for `{name}`; choose one of {list(choices)}.")


@PreTrainedConfig.register_subclass("primenet")
@dataclass
class PrimeNetConfig(PreTrainedConfig):
    """Configuration for :class:`~lerobot_primenet.modeling_primenet.PrimeNetPolicy`.

    Inputs: any of ``observation.state``, ``observation.environment_state`` and images
    (``observation.image`` / ``observation.images.*``); output: ``action``. Training batches carry
    every observation with a time axis of length ``n_obs_steps`` (oldest frame first), as
    LeRobotDataset returns them for ``observation_delta_indices``.
    """

    # --- History and key input -------------------------------------------------------------------
    # Number of observation frames the main module sees: x = (x_{t-n+1}, ..., x_t). The paper stacks 2
    # frames on MuJoCo and 7 on CARLA.
    n_obs_steps: int = 2
    # What k(x) extracts from the history: "last_frame" is the paper's k(x) = x_t; "last_k_frames" is
    # the most recent `key_frames` frames (must be fewer than `n_obs_steps`, or k(x) would be x itself).
    key_input: str = "last_frame"
    # Number of frames in the key input when `key_input="last_k_frames"` (ignored for "last_frame").
    key_frames: int = 1
    # What the priming module g sees: "key" = k(x) (PrimeNet); "history" = x (the paper's
    # "No-Key-Input" ablation, g(x) and f(x, zeta)).
    priming_input: str = "key"
    # What the main module f sees: "history" = x (PrimeNet); "key" = k(x) (the paper's
    # "k(x)-for-Both-Modules" ablation).
    main_input: str = "history"

    # --- Priming variable and fusion -------------------------------------------------------------
    # What zeta is: "output" = g's action prediction (PrimeNet); "early_feature" / "late_feature" = g's
    # first / last hidden layer (the paper's "layer2" / "avg-pool as zeta" ablations).
    zeta_source: str = "output"
    # Where zeta enters f: "late" = concatenated with f's last hidden features before the action head
    # (the paper's default); "middle" = concatenated with f's perception features (image encoder output
    # and the flattened state history), i.e. the input of f's MLP trunk; "early" = concatenated with
    # the raw inputs (appended to the state history and, for images, broadcast as extra channels).
    # Without images the perception features *are* the flattened state, so "middle" == "early".
    fusion: str = "late"
    # Detach zeta before it enters f, so the main loss cannot reach g and g stays a shortcut-free
    # coarse estimate (the paper's default; "w/o stop-gradient" is an ablation).
    stop_gradient: bool = True

    # --- Training --------------------------------------------------------------------------------
    # "joint" trains g and f together end to end (the paper); "two_stage" first trains only g for
    # `two_stage_priming_steps` optimisation steps, then freezes g and trains only f ("w/o end-to-end").
    training_mode: str = "joint"
    # Length of the first stage of `training_mode="two_stage"`, in optimisation steps.
    two_stage_priming_steps: int = 1000
    # Weight w of the priming loss l(g(k(x)), y) in the total loss.
    priming_loss_weight: float = 1.0
    # Behavioral-cloning loss l: "mse" (the paper's MuJoCo setting) or "l1" (its CARLA setting).
    loss: str = "mse"

    # --- Architecture ----------------------------------------------------------------------------
    # Hidden layer sizes of both modules' MLP trunks. Two hidden layers plus the action head are the
    # paper's "three-layer MLP" on MuJoCo.
    hidden_dims: tuple[int, ...] = (256, 256)
    # Output channels of the small CNN image encoder's convolutions (kernel 8/4/3, stride 4/2/1 for
    # the first three, stride 1 afterwards). No pretrained weights: nothing is downloaded.
    image_encoder_channels: tuple[int, ...] = (32, 64, 64)
    # Size of the feature vector each camera's CNN produces.
    image_feature_dim: int = 256

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

    # --- Optimizer preset (Adam, as in the paper) ------------------------------------------------
    # The paper uses 1e-4 on HalfCheetah/Ant and 1e-5 on Hopper with batch size 64.
    optimizer_lr: float = 1e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("key_input", self.key_input, KEY_INPUT_CHOICES)
        check_choice("priming_input", self.priming_input, MODULE_INPUT_CHOICES)
        check_choice("main_input", self.main_input, MODULE_INPUT_CHOICES)
        check_choice("fusion", self.fusion, FUSION_CHOICES)
        check_choice("zeta_source", self.zeta_source, ZETA_CHOICES)
        check_choice("training_mode", self.training_mode, TRAINING_MODE_CHOICES)
        check_choice("loss", self.loss, LOSS_CHOICES)
        if self.n_obs_steps < 1:
            raise ValueError(f"`n_obs_steps` must be >= 1, got {self.n_obs_steps}.")
        if self.key_input == "last_k_frames" and not 1 <= self.key_frames < self.n_obs_steps:
            raise ValueError(
                f"`key_input='last_k_frames'` needs 1 <= key_frames < n_obs_steps so that k(x) is a strict "
                f"part of the history, got key_frames={self.key_frames} with n_obs_steps={self.n_obs_steps} "
                "(a history of length 1 has no older frames to leave out)."
            )
        if not self.hidden_dims or any(d <= 0 for d in self.hidden_dims):
            raise ValueError(f"`hidden_dims` must be a non-empty list of positive sizes, got {self.hidden_dims}.")
        if self.zeta_source == "early_feature" and len(self.hidden_dims) < 2:
            raise ValueError("`zeta_source='early_feature'` needs at least two hidden layers in `hidden_dims`.")
        if self.priming_loss_weight < 0:
            raise ValueError(f"`priming_loss_weight` must be >= 0, got {self.priming_loss_weight}.")
        if self.two_stage_priming_steps < 0:
            raise ValueError(f"`two_stage_priming_steps` must be >= 0, got {self.two_stage_priming_steps}.")

    # --- LeRobot hooks -----------------------------------------------------------------------------
    @property
    def observation_delta_indices(self) -> list[int]:
        """History frames LeRobotDataset returns for every observation key: t-n+1, ..., t."""
        return list(range(1 - self.n_obs_steps, 1))

    @property
    def action_delta_indices(self) -> None:
        """PrimeNet predicts the current action only."""
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    @property
    def key_frame_indices(self) -> list[int]:
        """Positions on the history's time axis (0 = oldest) that make up the key input k(x)."""
        n_key = 1 if self.key_input == "last_frame" else self.key_frames
        return list(range(self.n_obs_steps - n_key, self.n_obs_steps))

    @property
    def observation_features(self) -> dict:
        """The input features the networks read, as stock LeRobot policies do: ``observation.state``,
        ``observation.environment_state`` and every camera. Other ``observation.*`` keys are ignored."""
        return {
            key: ft
            for key, ft in (self.input_features or {}).items()
            if (ft.type is FeatureType.STATE and key == OBS_STATE)
            or ft.type is FeatureType.ENV
            or ft.type is FeatureType.VISUAL
        }

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
        )

    def get_scheduler_preset(self) -> None:
        """Constant learning rate (LeRobot ships no plain linear decay without `diffusers`)."""
        return None

    def validate_features(self) -> None:
        """Fail early, naming the problem, when the dataset or env cannot feed this policy."""
        if not self.observation_features:
            given = sorted((self.input_features or {}).keys())
            raise ValueError(
                "PrimeNet needs at least one observation input: `observation.state`, "
                "`observation.environment_state` or an image (`observation.image`, `observation.images.*`). "
                f"The dataset/env provides only: {given}."
            )
        if "action" not in (self.output_features or {}):
            raise ValueError(
                f"PrimeNet needs an `action` output feature; got {sorted((self.output_features or {}).keys())}."
            )
        for key, ft in self.observation_features.items():
            expected_ndim = 3 if ft.type is FeatureType.VISUAL else 1
            if len(ft.shape) != expected_ndim:
                raise ValueError(
                    f"Feature `{key}` has shape {tuple(ft.shape)}; PrimeNet expects "
                    + ("(channels, height, width) for images." if expected_ndim == 3 else "a flat vector (dim,).")
                )
