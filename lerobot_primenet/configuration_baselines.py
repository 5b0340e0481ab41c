"""Configurations of the baselines PrimeNet is compared with, one registered policy type per method.

Every baseline shares the history pipeline, backbones, loss and optimizer preset of
:class:`~lerobot_primenet.common.configuration_history.HistoryBCConfig`, so a comparison with
``--policy.type=primenet`` differs only in the method. Modeling: :mod:`.modeling_baselines`.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from .common.configuration_history import HistoryBCConfig, check_choice

OBSERVATION_INPUT_CHOICES = ("history", "key")


@PreTrainedConfig.register_subclass("bc")
@dataclass
class BCConfig(HistoryBCConfig):
    """Plain behavioral cloning (the paper's "vanilla BC" and "key-input-only").

    ``observation_input="history"`` is BC from the observation history (BC-OH, the copycat-prone
    baseline); ``"key"`` is BC from the key input only (BC-SO, the current frame by default).
    """

    # What the network sees: "history" (BC-OH) or "key" = k(x) (BC-SO).
    observation_input: str = "history"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("observation_input", self.observation_input, OBSERVATION_INPUT_CHOICES)


@PreTrainedConfig.register_subclass("average_ensemble")
@dataclass
class AverageEnsembleConfig(HistoryBCConfig):
    """Average-ensemble (paper appendix E): the mean of a BC-OH and a BC-SO action at test time.

    Both members have this config's backbone and are trained side by side on the same batches, each
    with its own BC loss. Their parameters and losses do not interact and Adam is per-parameter, so
    this is exactly two separately trained BC models whose outputs are averaged.
    """


@PreTrainedConfig.register_subclass("history_dropout")
@dataclass
class HistoryDropoutConfig(HistoryBCConfig):
    """History-dropout (Bansal et al., ChauffeurNet, RSS 2019 / arXiv 2018): BC-OH with dropout on the
    historical frames -- every frame that is not part of the key input (the current frame).

    State entries are dropped element-wise; image frames channel-wise (whole channels erased, as the
    paper describes). Active only in training mode.
    """

    # Probability of erasing each historical state entry / image channel during training.
    history_dropout_p: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 <= self.history_dropout_p < 1.0:
            raise ValueError(f"`history_dropout_p` must be in [0, 1), got {self.history_dropout_p}.")


@PreTrainedConfig.register_subclass("keyframe")
@dataclass
class KeyFrameConfig(HistoryBCConfig):
    """KeyFrame (Wen et al., "Keyframe-Focused Visual Imitation Learning", ICML 2021).

    An action-prediction module (APM, an MLP on the previous `apm_num_actions` actions taken every
    `apm_stride` steps: a_{t-s}, ..., a_{t-n*s}) predicts a_t. Samples where it errs most are action
    change points; the `keyframe_top_fraction` of each batch with the largest APM error get weight
    `keyframe_weight` in the BC-OH loss, the rest weight 1, and the weighted loss is averaged (the
    authors' code sums it, which only rescales the learning rate). The APM trains jointly on its own
    MSE; the weights use its error detached, ranked within the batch.
    """

    apm_num_actions: int = 9  # previous actions the APM sees (authors' code: 9)
    apm_stride: int = 3  # steps between them (authors' code: 3)
    apm_hidden_dims: tuple[int, ...] = (256, 256)
    keyframe_top_fraction: float = 0.1  # share of each batch up-weighted (authors: top 10%)
    keyframe_weight: float = 5.0  # their weight (authors: 5)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.apm_num_actions < 1 or self.apm_stride < 1:
            raise ValueError("`apm_num_actions` and `apm_stride` must be >= 1.")
        if not 0.0 < self.keyframe_top_fraction <= 1.0:
            raise ValueError(f"`keyframe_top_fraction` must be in (0, 1], got {self.keyframe_top_fraction}.")

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t - n*s}, ..., a_{t - s}, a_t (oldest first)."""
        return [-self.apm_stride * k for k in range(self.apm_num_actions, 0, -1)] + [0]


@PreTrainedConfig.register_subclass("fca")
@dataclass
class FCAConfig(HistoryBCConfig):
    """Fighting Copycat Agents (Wen et al., NeurIPS 2020).

    The history is encoded into an embedding phi (the trunk's last hidden layer); an adversary
    D(phi, a_t) predicts the previous action a_{t-1} from it, conditioned on the current action so that
    only information about a_{t-1} *beyond* what a_t explains is removed. The encoder is trained through
    a gradient-reversal layer to defeat D while the policy head predicts a_t:
    loss = l(pi(phi), a_t) + l(D(GRL(phi), a_t), a_{t-1}).
    """

    adversary_weight: float = 0.1  # lambda of the gradient reversal (encoder gets -lambda * dL_adv)
    adversary_hidden_dims: tuple[int, ...] = (256, 256)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.adversary_weight < 0:
            raise ValueError(f"`adversary_weight` must be >= 0, got {self.adversary_weight}.")

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t-1} (the adversary's target) and a_t."""
        return [-1, 0]


@PreTrainedConfig.register_subclass("rap")
@dataclass
class RAPConfig(HistoryBCConfig):
    """Residual Action Prediction (Chuang et al., "Resolving Copycat Problems in Visual Imitation
    Learning via Residual Action Prediction", ECCV 2022).

    A history module encodes x and predicts the action residual a_t - a_{t-1} (so its features describe
    how the action changes, not what it was). A single-frame module sees k(x) and the history embedding
    with stop-gradient and predicts a_t, which is the policy's action. The previous action plus the
    predicted residual is a second estimate of a_t, reported in training logs.
    """

    residual_loss_weight: float = 1.0

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t-1} (for the residual target) and a_t."""
        return [-1, 0]


@PreTrainedConfig.register_subclass("palr")
@dataclass
class PALRConfig(HistoryBCConfig):
    """Past Action Leakage Regularisation (Seo et al., NeurIPS 2023).

    BC-OH plus alpha * HSCIC(phi, a_{t-1} | a_t): the Hilbert-Schmidt conditional independence criterion
    (Park & Muandet, 2020) between the history embedding phi and the previous action given the current
    action, estimated on each batch with Gaussian kernels (bandwidth: median heuristic) and kernel
    ridge regression on a_t (ridge `hscic_ridge`).
    """

    hscic_weight: float = 1.0  # alpha
    hscic_ridge: float = 1e-2  # ridge regulariser of the conditional mean embedding

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.hscic_weight < 0 or self.hscic_ridge <= 0:
            raise ValueError("`hscic_weight` must be >= 0 and `hscic_ridge` > 0.")

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t-1} and a_t."""
        return [-1, 0]
