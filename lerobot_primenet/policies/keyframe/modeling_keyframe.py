"""The keyframe policy (the method, its sources and its options: the config class in :mod:`.configuration_keyframe`)."""

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.utils.constants import ACTION
from torch import Tensor

from ...common.backbones import leaky_mlp
from ...common.modeling_history import HistoryPolicy, reduce_loss
from .configuration_keyframe import KeyFrameConfig


class KeyFramePolicy(HistoryPolicy):
    """BC-OH whose loss up-weights the samples a pre-trained, then frozen, action-prediction module
    predicts worse than a dataset-level threshold (phases: see :class:`KeyFrameConfig`)."""

    config_class = KeyFrameConfig

    def __init__(self, config: KeyFrameConfig, **kwargs):
        super().__init__(config, **kwargs)

    name = "keyframe"

    def build(self) -> None:
        cfg = self.config
        self.network = self.history_network()
        self.apm = leaky_mlp(cfg.apm_num_actions * cfg.action_dim, tuple(cfg.apm_hidden_dims), cfg.action_dim)
        # Optimisation steps taken so far (drives the APM pre-training phase).
        self.register_buffer("num_train_steps", torch.zeros((), dtype=torch.long))
        # Uniform reservoir sample of the frozen APM's per-sample errors on the training batches, and the
        # number of errors offered to it; the dataset-level threshold is a quantile of its filled part.
        self.register_buffer("apm_error_reservoir", torch.zeros(cfg.keyframe_reservoir_size))
        self.register_buffer("apm_errors_seen", torch.zeros((), dtype=torch.long))

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # Checkpoints made before the pre-training phase existed trained their APM jointly for the whole
        # run: load them as past pre-training, with an empty reservoir that refills once training resumes.
        if prefix + "num_train_steps" not in state_dict:
            state_dict[prefix + "num_train_steps"] = torch.tensor(self.config.apm_pretrain_steps)
            state_dict.setdefault(prefix + "apm_error_reservoir", torch.zeros_like(self.apm_error_reservoir))
            state_dict.setdefault(prefix + "apm_errors_seen", torch.zeros_like(self.apm_errors_seen))
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def get_optim_params(self) -> list[dict]:
        """Two Adam parameter groups: the policy network (the shared preset) and the APM (its own Adam)."""
        return self.param_groups_with(self.apm, lr=self.config.apm_lr, betas=tuple(self.config.apm_betas))

    def predict(self, history, key):
        return self.network(history)[0]

    def in_apm_pretraining(self) -> bool:
        """True during the first `apm_pretrain_steps` optimisation steps, which train only the APM."""
        return int(self.num_train_steps) < self.config.apm_pretrain_steps

    def apm_error(self, batch: dict[str, Tensor]) -> Tensor:
        """Per-sample squared error of the APM's prediction of a_t from the previous actions, (B,)."""
        actions = batch[ACTION]
        expected = self.config.apm_num_actions + 1
        if actions.ndim != 3 or actions.shape[1] != expected:
            raise ValueError(f"KeyFrame needs `action` as (B, {expected}, A), got {tuple(actions.shape)}.")
        prediction = self.apm(actions[:, :-1].flatten(1))
        return F.mse_loss(prediction, actions[:, -1], reduction="none").mean(-1)

    def freeze_apm(self) -> None:
        """Stop the APM's gradients and drop those left from pre-training, which Adam would step on."""
        for parameter in self.apm.parameters():
            parameter.requires_grad_(False)
            parameter.grad = None

    @torch.no_grad()
    def add_to_reservoir(self, errors: Tensor) -> None:
        """Offer ``errors`` (B,) to the reservoir, one after another (reservoir sampling, Algorithm R).

        The first `keyframe_reservoir_size` errors fill it; after that, the n-th error offered (0-based)
        replaces a uniformly chosen slot with probability size / (n + 1). The reservoir thus stays a
        uniform sample of every error offered. Where two errors of the batch pick the same slot, the later one wins, as
        in the sequential algorithm.
        """
        reservoir = self.apm_error_reservoir
        size, count = reservoir.numel(), errors.numel()
        position = int(self.apm_errors_seen) + torch.arange(count, device=reservoir.device)
        draw = (torch.rand(count, device=reservoir.device) * (position + 1)).long()
        slot = torch.where(position < size, position, torch.minimum(draw, position))
        keep = slot < size
        order = torch.arange(count, device=reservoir.device)
        last = torch.full((size,), -1, dtype=torch.long, device=reservoir.device)
        last.scatter_reduce_(0, slot[keep], order[keep], reduce="amax")
        written = last >= 0
        reservoir[written] = errors.detach().flatten().to(reservoir)[last[written]]
        self.apm_errors_seen += count

    def keyframe_threshold(self, apm_error: Tensor | None = None) -> Tensor:
        """The ``1 - keyframe_top_fraction`` quantile of the reservoir's errors (of ``apm_error``, the
        batch's, while the reservoir is still empty)."""
        filled = min(int(self.apm_errors_seen), self.apm_error_reservoir.numel())
        if filled:
            errors = self.apm_error_reservoir[:filled]
        elif apm_error is not None:
            errors = apm_error.detach()
        else:
            raise ValueError("The reservoir is empty: pass the batch's APM errors.")
        return torch.quantile(errors.float(), 1.0 - self.config.keyframe_top_fraction)

    def keyframe_weights(self, apm_error: Tensor, threshold: Tensor) -> Tensor:
        """`keyframe_weight` where the APM error is above ``threshold``, else 1."""
        weight = torch.full_like(apm_error, self.config.keyframe_weight)
        return torch.where(apm_error > threshold, weight, torch.ones_like(apm_error)).detach()

    def compute_loss(self, batch, reduction: str = "mean"):
        training_step = self.training and torch.is_grad_enabled()
        if self.in_apm_pretraining():
            apm_error = self.apm_error(batch)
            if training_step:
                self.num_train_steps.add_(1)  # in place: no module attribute set per step
            info = {"apm_loss": apm_error.mean().item(), "apm_pretraining": 1.0}
            return reduce_loss(apm_error, reduction), info
        self.freeze_apm()
        with torch.no_grad():
            apm_error = self.apm_error(batch)
        if training_step:
            self.add_to_reservoir(apm_error)
            self.num_train_steps.add_(1)  # in place: no module attribute set per step
        threshold = self.keyframe_threshold(apm_error)
        weights = self.keyframe_weights(apm_error, threshold)
        bc = self.bc_loss(self.predict(*self.split_batch(batch)), self.target_actions(batch))
        info = {
            "bc_loss": bc.mean().item(),
            "apm_loss": apm_error.mean().item(),
            "apm_pretraining": 0.0,
            "keyframe_threshold": threshold.item(),
            "keyframe_share": (weights != 1.0).float().mean().item(),
        }
        return reduce_loss(weights * bc, reduction), info
