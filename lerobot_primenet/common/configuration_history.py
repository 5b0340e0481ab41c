"""Configuration shared by every policy of the plugin: behavioral cloning from an observation history.

PrimeNet and all its baselines read the same inputs (a history of T frames, of which a key input k(x)
is cut), build the same backbones and use the same optimizer preset, so a comparison between two
``--policy.type`` values differs only in the method. Method configs subclass :class:`HistoryBCConfig`
and add their own fields.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.utils.constants import OBS_STATE

from .backbones import IMAGE_BACKBONES
from .optimizers import FusedAdamConfig
from .schedulers import LinearDecaySchedulerConfig, PlateauDecaySchedulerConfig

KEY_INPUT_CHOICES = ("last_frame", "last_k_frames")
LOSS_CHOICES = ("mse", "l1")
LR_SCHEDULE_CHOICES = ("linear_decay", "plateau_decay", "constant")


def check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    """Raise a ValueError that names the option, the bad value and the allowed values."""
    if value not in choices:
        raise ValueError(f"Unknown value {value!r} for `{name}`; choose one of {list(choices)}.")


def check_positive_int(name: str, value: int) -> None:
    """Raise a ValueError naming the option unless ``value`` >= 1."""
    if value < 1:
        raise ValueError(f"`{name}` must be >= 1, got {value}.")


def check_hidden_dims(name: str, dims: tuple[int, ...]) -> None:
    """Raise a ValueError naming the option unless ``dims`` is a non-empty list of positive sizes."""
    if not dims or any(d <= 0 for d in dims):
        raise ValueError(f"`{name}` must be a non-empty list of positive sizes, got {dims}.")


def check_adam(lr_name: str, lr: float, betas_name: str, betas: tuple[float, float]) -> None:
    """Options of a method's own Adam parameter group."""
    if lr <= 0:
        raise ValueError(f"`{lr_name}` must be > 0, got {lr}.")
    if len(betas) != 2 or not all(0.0 <= b < 1.0 for b in betas):
        raise ValueError(f"`{betas_name}` must be two numbers in [0, 1), got {betas}.")


@dataclass
class HistoryBCConfig(PreTrainedConfig):
    """Common fields of the plugin's policies (not a policy type itself).

    Inputs: any of ``observation.state``, ``observation.environment_state`` and images
    (``observation.image`` / ``observation.images.*``); output: ``action``. Training batches carry
    every observation with a time axis of length ``n_obs_steps`` (oldest frame first), as
    LeRobotDataset returns them for ``observation_delta_indices``.
    """

    # --- History and key input -------------------------------------------------------------------
    # Number of observation frames in the history x = (x_{t-n+1}, ..., x_t). The paper stacks 2 frames
    # on MuJoCo and 7 on CARLA.
    n_obs_steps: int = 2
    # What the key input k(x) is: "last_frame" is the paper's k(x) = x_t; "last_k_frames" is the most
    # recent `key_frames` frames (must be fewer than `n_obs_steps`, or k(x) would be x itself).
    key_input: str = "last_frame"
    # Number of frames in the key input when `key_input="last_k_frames"` (ignored for "last_frame").
    key_frames: int = 1

    # --- Loss ------------------------------------------------------------------------------------
    # Behavioral-cloning loss: "mse" (the paper's MuJoCo setting) or "l1" (its CARLA setting).
    loss: str = "mse"

    # --- Architecture (shared backbones, see lerobot_primenet.common.backbones) --------------------
    # Hidden layer sizes of the MLP trunk(s). Two hidden layers plus the action head are the paper's
    # "three-layer MLP" on MuJoCo.
    hidden_dims: tuple[int, ...] = (256, 256)
    # Output channels of the small CNN image encoder's convolutions (kernel 8/4/3, stride 4/2/1 for
    # the first three, 3/1 afterwards). No pretrained weights: nothing is downloaded.
    image_encoder_channels: tuple[int, ...] = (32, 64, 64)
    # Size of the feature vector each camera's CNN produces.
    image_feature_dim: int = 256
    # Image encoder: "small_cnn" (default, trains on CPU) or torchvision "resnet18" / "resnet34" on the
    # channel-stacked frames (the paper's CILRS uses a ResNet-34).
    image_backbone: str = "small_cnn"
    # torchvision weights for the ResNet, e.g. "ResNet18_Weights.IMAGENET1K_V1" (torchvision downloads
    # them unless they are cached); None = random initialisation, nothing downloaded.
    pretrained_backbone_weights: str | None = None

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

    # --- Optimizer and scheduler presets (Adam, as in the paper) ---------------------------------
    # The paper uses 1e-4 on HalfCheetah/Ant and 1e-5 on Hopper with batch size 64.
    optimizer_lr: float = 1e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 0.0
    # Gradient-norm clipping of the preset; 0 = none. 10 is LeRobot's AdamConfig default; the paper
    # mentions no clipping, so its protocol configs set 0.
    optimizer_grad_clip_norm: float = 10.0
    # Adam's fused kernel (one call per parameter group; :mod:`lerobot_primenet.common.optimizers`): the
    # same update up to float rounding and markedly faster on small networks. False = LeRobot's plain
    # ``adam`` (torch's default kernels), the preset of checkpoints saved before this option.
    optimizer_fused: bool = True
    # Learning-rate schedule of the preset: "linear_decay" (to 0 over the run's steps, the paper's
    # MuJoCo schedule), "plateau_decay" (x0.1 after 5000 steps without a lower training loss, until
    # 1e-7: the paper's CARLA schedule) or "constant".
    lr_schedule: str = "linear_decay"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("key_input", self.key_input, KEY_INPUT_CHOICES)
        check_choice("loss", self.loss, LOSS_CHOICES)
        check_choice("lr_schedule", self.lr_schedule, LR_SCHEDULE_CHOICES)
        if not self.optimizer_grad_clip_norm >= 0:
            raise ValueError(
                f"`optimizer_grad_clip_norm` must be >= 0 (0 = no clipping), got {self.optimizer_grad_clip_norm}."
            )
        check_choice("image_backbone", self.image_backbone, IMAGE_BACKBONES)
        if self.pretrained_backbone_weights and self.image_backbone == "small_cnn":
            raise ValueError("`pretrained_backbone_weights` needs image_backbone=resnet18 or resnet34.")
        if self.n_obs_steps < 1:
            raise ValueError(f"`n_obs_steps` must be >= 1, got {self.n_obs_steps}.")
        if self.key_input == "last_k_frames" and not 1 <= self.key_frames < self.n_obs_steps:
            raise ValueError(
                f"`key_input='last_k_frames'` needs 1 <= key_frames < n_obs_steps so that k(x) is a strict "
                f"part of the history, got key_frames={self.key_frames} with n_obs_steps={self.n_obs_steps} "
                "(a history of length 1 has no older frames to leave out)."
            )
        check_hidden_dims("hidden_dims", self.hidden_dims)

    # --- LeRobot hooks -----------------------------------------------------------------------------
    @property
    def observation_delta_indices(self) -> list[int]:
        """History frames LeRobotDataset returns for every observation key: t-n+1, ..., t."""
        return list(range(1 - self.n_obs_steps, 1))

    @property
    def action_delta_indices(self) -> list[int] | None:
        """Only the current action by default; methods that need past actions override this."""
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

    @property
    def action_dim(self) -> int:
        return self.output_features["action"].shape[0]

    def backbone_kwargs(self) -> dict:
        """Keyword arguments of :class:`~lerobot_primenet.common.backbones.PolicyNetwork` shared by methods."""
        return {
            "features": self.observation_features,
            "action_dim": self.action_dim,
            "hidden_dims": tuple(self.hidden_dims),
            "image_channels": tuple(self.image_encoder_channels),
            "image_feature_dim": self.image_feature_dim,
            "image_backbone": self.image_backbone,
            "pretrained_weights": self.pretrained_backbone_weights,
        }

    def get_optimizer_preset(self) -> AdamConfig:
        preset = FusedAdamConfig if self.optimizer_fused else AdamConfig
        return preset(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> LinearDecaySchedulerConfig | PlateauDecaySchedulerConfig | None:
        """The ``lr_schedule`` preset; None is a constant rate."""
        if self.lr_schedule == "linear_decay":
            return LinearDecaySchedulerConfig()
        if self.lr_schedule == "plateau_decay":
            return PlateauDecaySchedulerConfig()
        return None

    def validate_features(self) -> None:
        """Fail early, naming the problem, when the dataset or env cannot feed this policy."""
        if not self.observation_features:
            given = sorted((self.input_features or {}).keys())
            raise ValueError(
                f"{type(self).__name__} needs at least one observation input: `observation.state`, "
                "`observation.environment_state` or an image (`observation.image`, `observation.images.*`). "
                f"The dataset/env provides only: {given}."
            )
        if "action" not in (self.output_features or {}):
            raise ValueError(
                f"An `action` output feature is needed; got {sorted(self.output_features or {})}."
            )
        for key, ft in self.observation_features.items():
            expected_ndim = 3 if ft.type is FeatureType.VISUAL else 1
            if len(ft.shape) != expected_ndim:
                raise ValueError(
                    f"Feature `{key}` has shape {tuple(ft.shape)}; expected "
                    + (
                        "(channels, height, width) for images."
                        if expected_ndim == 3
                        else "a flat vector (dim,)."
                    )
                )
