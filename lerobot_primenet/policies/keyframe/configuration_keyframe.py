"""Configuration of the KeyFrame policy; modeling: :mod:`.modeling_keyframe`."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig, check_adam, check_hidden_dims, check_positive_int


@PreTrainedConfig.register_subclass("keyframe")
@dataclass
class KeyFrameConfig(HistoryBCConfig):
    """KeyFrame (Wen et al., "Keyframe-Focused Visual Imitation Learning", ICML 2021).

    An action-prediction module (APM: an MLP on the previous `apm_num_actions` actions taken every
    `apm_stride` steps, a_{t-n*s}, ..., a_{t-s}) predicts a_t. Samples where it fails are action change
    points ("keyframes") and get weight `keyframe_weight` in the BC-OH loss, the rest weight 1.

    Training has two phases, both inside the policy, so plain ``lerobot-train`` runs it:

    1. The first `apm_pretrain_steps` optimisation steps train only the APM, on its own MSE; the policy
       network gets no gradient. The steps count towards ``--steps``: add `apm_pretrain_steps` to give
       the policy as many updates as the other methods get.
    2. Then the APM is frozen, so each sample's APM error is fixed. The threshold is dataset-level: the
       ``1 - keyframe_top_fraction`` quantile of the frozen APM's errors over the training data, estimated
       from a uniform reservoir sample (`keyframe_reservoir_size` errors) of every training batch seen since
       the freeze. Samples whose error is above it get the weight; the weighted loss is averaged (the
       authors' code sums it, which only rescales the learning rate).

    The step counter and the reservoir are buffers, so they survive checkpoints and resume. The APM has
    its own Adam parameter group (`apm_lr`, `apm_betas`), the authors' separate optimiser; the policy
    network keeps the shared optimizer preset.

    Defaults and their sources, in the authors' code (github.com/AlvinWen428/keyframe-focused-imitation-
    learning, which is CARLA-only):

    - `apm_num_actions=9`, `apm_hidden_dims=(300,)`: ``action_correlation/get_importance_weights.py``
      (``--prev-actions 9``, ``--curr-actions 1``, ``--neurons 300``); LeakyReLU(0.2) as in
      ``action_correlation/action_correlation_model.py`` (``ActionModel``).
    - `apm_stride=1`: that code steps 3 dataset entries back per previous action, but its dataset stores
      the three cameras (centre, left, right) of each time step one after another
      (``input/coil_dataset.py``, ``previous_frame_action_step = 3``), so the previous actions are the 9
      consecutive time steps a_{t-9}, ..., a_{t-1}.
    - `apm_lr=1e-3`, `apm_betas=(0.9, 0.999)`: ``action_correlation_model.py`` (``train_ape_model``). It
      pre-trains for 300 epochs at batch 512 on 80% of the data, decaying the learning rate by 0.1 after
      each third. Here the group follows the run's learning-rate schedule, as every group does, and
      `apm_pretrain_steps=2000` policy batches are used. That is not the authors' number: 300 epochs of a
      20k-frame set at batch 512 is about 9.4k steps.
    - `keyframe_top_fraction=0.1`, `keyframe_weight=5.0`: ``configs/coil_global.py`` (``THRESHOLD_RATIO``,
      ``THRESHOLD_WEIGHT``); ``input/coil_dataset.py`` (``get_action_predict_loss_threshold``: the
      threshold is the ``int(N * ratio)``-th largest error of the whole dataset) and ``network/loss.py``
      (weight ``W`` where the error is above it, else 1).

    MuJoCo vs CARLA: the paper reports both (image-based MuJoCo and CARLA), but the authors released only
    the CARLA code. There the APM's error weights
    steer/throttle/brake by 0.5/0.45/0.05, and the policy loss is L1. Here the APM error is the mean squared
    error over the normalised action dimensions on every benchmark. The policy loss is this config's
    `loss` (MSE on MuJoCo, L1 on the driving benchmark). The same APM window (9 consecutive previous
    actions) is used on both.
    """

    apm_num_actions: int = 9  # previous actions the APM sees
    apm_stride: int = 1  # time steps between them
    apm_hidden_dims: tuple[int, ...] = (300,)
    apm_pretrain_steps: int = 2000  # phase 1: optimisation steps that train only the APM
    apm_lr: float = 1e-3  # Adam learning rate of the APM's parameter group
    apm_betas: tuple[float, float] = (0.9, 0.999)
    # Share of the training data (not of each batch) above the dataset-level APM-error threshold.
    keyframe_top_fraction: float = 0.1
    keyframe_weight: float = 5.0  # loss weight of the samples above the threshold
    keyframe_reservoir_size: int = 10_000  # frozen-APM errors kept to estimate the threshold

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("apm_num_actions", "apm_stride", "keyframe_reservoir_size"):
            check_positive_int(name, getattr(self, name))
        if self.apm_pretrain_steps < 0:
            raise ValueError(f"`apm_pretrain_steps` must be >= 0, got {self.apm_pretrain_steps}.")
        check_hidden_dims("apm_hidden_dims", self.apm_hidden_dims)
        check_adam("apm_lr", self.apm_lr, "apm_betas", self.apm_betas)
        if not 0.0 < self.keyframe_top_fraction <= 1.0:
            raise ValueError(f"`keyframe_top_fraction` must be in (0, 1], got {self.keyframe_top_fraction}.")
        if self.keyframe_weight <= 0:
            raise ValueError(f"`keyframe_weight` must be > 0, got {self.keyframe_weight}.")

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t - n*s}, ..., a_{t - s}, a_t (oldest first)."""
        return [-self.apm_stride * k for k in range(self.apm_num_actions, 0, -1)] + [0]
