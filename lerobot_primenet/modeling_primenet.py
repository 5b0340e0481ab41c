"""PrimeNet policy (Wen et al., ICML 2022, section 3.2; MuJoCo architecture of appendix G).

    zeta  = g(k(x))                      priming module, sees only the key input (default x_t)
    a_hat = f(x, sg(zeta))               main module, sees the full history plus the priming variable
    loss  = l(a_hat, a) + w * l(zeta, a)

Shapes (B = batch, T = n_obs_steps, K = key frames, A = action dim):
    batch["observation.state"]            (B, T, D)   full history x (from LeRobotDataset / the queue)
    batch["key_input.observation.state"]  (B, K, D)   k(x), added by the preprocessor's key-input step
    batch["action"]                       (B, A)      target action a_t
    select_action(...) -> (B, A)
"""

from __future__ import annotations

from collections import deque

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.policies.utils import populate_queues
from lerobot.utils.constants import ACTION
from torch import Tensor, nn

from .backbones import PolicyNetwork
from .configuration_primenet import PrimeNetConfig
from .processor_primenet import KEY_INPUT_PREFIX, add_key_input, key_input_name


class PrimeNetModel(nn.Module):
    """The two networks: priming module g and main module f, sharing the plugin's backbones."""

    def __init__(self, config: PrimeNetConfig):
        super().__init__()
        self.config = config
        features = config.observation_features
        action_dim = config.output_features[ACTION].shape[0]
        n_key, n_hist = len(config.key_frame_indices), config.n_obs_steps
        common = {
            "features": features,
            "action_dim": action_dim,
            "hidden_dims": tuple(config.hidden_dims),
            "image_channels": tuple(config.image_encoder_channels),
            "image_feature_dim": config.image_feature_dim,
        }
        self.priming = PolicyNetwork(n_frames=n_key if config.priming_input == "key" else n_hist, **common)
        zeta_dim = {
            "output": action_dim,
            "early_feature": config.hidden_dims[0],
            "late_feature": config.hidden_dims[-1],
        }[config.zeta_source]
        self.main = PolicyNetwork(
            n_frames=n_key if config.main_input == "key" else n_hist,
            fusion_dim=zeta_dim,
            fusion_stage=config.fusion,
            **common,
        )

    def forward(
        self, history: dict[str, Tensor], key: dict[str, Tensor], freeze_priming: bool = False
    ) -> tuple[Tensor, Tensor, Tensor]:
        """Return (final action f(x, zeta), priming action g(k(x)), zeta as fed to f).

        ``history`` and ``key`` map feature keys to (B, T, ...) and (B, K, ...) windows.
        ``freeze_priming`` runs g without gradients (second stage of two-stage training).
        """
        cfg = self.config
        priming_frames = key if cfg.priming_input == "key" else history
        with torch.set_grad_enabled(torch.is_grad_enabled() and not freeze_priming):
            priming_action, priming_hiddens = self.priming(priming_frames)
        zeta = {
            "output": priming_action,
            "early_feature": priming_hiddens[0],
            "late_feature": priming_hiddens[-1],
        }[cfg.zeta_source]
        if cfg.stop_gradient:
            zeta = zeta.detach()
        action, _ = self.main(key if cfg.main_input == "key" else history, zeta)
        return action, priming_action, zeta


class PrimeNetPolicy(PreTrainedPolicy):
    """LeRobot policy wrapper: losses, the two-stage schedule and the per-episode history queue."""

    config_class = PrimeNetConfig
    name = "primenet"

    def __init__(self, config: PrimeNetConfig, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.model = PrimeNetModel(config)
        # Optimisation steps taken so far; drives the two-stage schedule and survives checkpoints.
        self.register_buffer("num_train_steps", torch.zeros((), dtype=torch.long))
        self.reset()

    @property
    def feature_keys(self) -> list[str]:
        return list(self.config.observation_features)

    def get_optim_params(self) -> list[nn.Parameter]:
        return list(self.parameters())

    def reset(self) -> None:
        """Clear the observation history; call at the start of every episode (lerobot-eval does)."""
        self._queues = {key: deque(maxlen=self.config.n_obs_steps) for key in self.feature_keys}

    # --- Inference ---------------------------------------------------------------------------------
    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """One frame per env in, one action per env out: (B, *feature_shape) -> (B, A).

        The queue starts filled with copies of the episode's first frame, exactly like LeRobotDataset
        pads history windows at an episode start.
        """
        return self.predict_action_chunk(batch)[:, 0]

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """Push the frame into the history queue and predict; returns (B, 1, A)."""
        for key in self.feature_keys:
            if key not in batch:
                raise KeyError(f"PrimeNet input `{key}` is missing from the observation (got {sorted(batch)}).")
            expected = tuple(self.config.input_features[key].shape)
            if tuple(batch[key].shape[1:]) != expected:
                raise ValueError(
                    f"PrimeNet input `{key}` has shape {tuple(batch[key].shape)} at inference; expected "
                    f"(batch, {', '.join(map(str, expected))}). Pass one frame per env; the policy keeps the history."
                )
        self._queues = populate_queues(self._queues, batch)
        history = {key: torch.stack(list(self._queues[key]), dim=1) for key in self.feature_keys}
        inputs = add_key_input(history, self.feature_keys, self.config.key_frame_indices)
        action, _, _ = self.model(*self._split(inputs))
        return action.unsqueeze(1)

    # --- Training ----------------------------------------------------------------------------------
    def _split(self, batch: dict[str, Tensor]) -> tuple[dict[str, Tensor], dict[str, Tensor]]:
        """Pick (history windows, key windows) out of a preprocessed batch, with clear errors."""
        history, key = {}, {}
        n_key = len(self.config.key_frame_indices)
        for name in self.feature_keys:
            if name not in batch:
                raise KeyError(f"PrimeNet input `{name}` is missing from the batch (got {sorted(batch)}).")
            if key_input_name(name) not in batch:
                raise KeyError(
                    f"`{key_input_name(name)}` is missing: PrimeNet batches must go through its preprocessor "
                    "(make_primenet_pre_post_processors), whose key-input step adds k(x)."
                )
            history[name], key[name] = batch[name], batch[key_input_name(name)]
            if history[name].shape[1] != self.config.n_obs_steps or key[name].shape[1] != n_key:
                raise ValueError(
                    f"`{name}` windows have {history[name].shape[1]} history / {key[name].shape[1]} key frames; "
                    f"the config expects n_obs_steps={self.config.n_obs_steps} and {n_key} key frame(s)."
                )
        return history, key

    def _bc_loss(self, prediction: Tensor, target: Tensor) -> Tensor:
        """Per-sample behavioral-cloning loss, (B, A) x (B, A) -> (B,)."""
        if self.config.loss == "mse":
            return F.mse_loss(prediction, target, reduction="none").mean(-1)
        return F.l1_loss(prediction, target, reduction="none").mean(-1)

    def in_priming_stage(self) -> bool:
        """True while two-stage training is still in its first (priming-only) stage."""
        return (
            self.config.training_mode == "two_stage"
            and int(self.num_train_steps) < self.config.two_stage_priming_steps
        )

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """Training loss l(f(x, zeta), a) + w * l(g(k(x)), a); ``reduction="none"`` gives (B,)."""
        if ACTION not in batch:
            raise KeyError(f"The training batch has no `{ACTION}` (got {sorted(batch)}).")
        target = batch[ACTION]
        if target.ndim != 2:
            raise ValueError(f"PrimeNet predicts one action per sample; `action` must be (B, A), got {tuple(target.shape)}.")
        priming_stage = self.in_priming_stage()
        second_stage = self.config.training_mode == "two_stage" and not priming_stage
        action, priming_action, _ = self.model(*self._split(batch), freeze_priming=second_stage)
        main_loss = self._bc_loss(action, target)
        priming_loss = self._bc_loss(priming_action, target)
        if priming_stage:
            loss = priming_loss
        elif second_stage:
            loss = main_loss
        else:
            loss = main_loss + self.config.priming_loss_weight * priming_loss
        if self.training and torch.is_grad_enabled():
            self.num_train_steps += 1
        info = {
            "main_loss": main_loss.mean().item(),
            "priming_loss": priming_loss.mean().item(),
            "priming_stage": float(priming_stage),
        }
        if reduction == "none":
            return loss, info
        if reduction != "mean":
            raise ValueError(f"Unknown reduction {reduction!r}; choose 'mean' or 'none'.")
        return loss.mean(), info


__all__ = ["KEY_INPUT_PREFIX", "PrimeNetModel", "PrimeNetPolicy"]
