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

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor, nn

from ...common.backbones import PolicyNetwork
from ...common.modeling_history import HistoryPolicyMixin, reduce_loss
from .configuration_primenet import PrimeNetConfig


class PrimeNetModel(nn.Module):
    """The two networks: priming module g and main module f, built from the plugin's shared backbones."""

    def __init__(self, config: PrimeNetConfig):
        super().__init__()
        self.config = config
        n_key, n_hist = len(config.key_frame_indices), config.n_obs_steps
        common = config.backbone_kwargs()
        self.priming = PolicyNetwork(n_frames=n_key if config.priming_input == "key" else n_hist, **common)
        zeta_dim = {
            "output": config.action_dim,
            "early_feature": config.hidden_dims[0],
            "late_feature": config.hidden_dims[-1],
        }[config.zeta_source]
        self.main = PolicyNetwork(
            n_frames=n_key if config.main_input == "key" else n_hist,
            fusion_dim=zeta_dim,
            fusion_stage=config.fusion_stage,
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


class PrimeNetPolicy(HistoryPolicyMixin, PreTrainedPolicy):
    """LeRobot policy: PrimeNet's losses and two-stage schedule; history queue from the mixin."""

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

    def predict(self, history: dict[str, Tensor], key: dict[str, Tensor]) -> Tensor:
        return self.model(history, key)[0]

    def history_embedding_module(self) -> nn.Module:
        """The main module's last hidden layer (before zeta joins, for late fusion): the diagnostics' probe."""
        return self.model.main.trunk[-1]

    def in_priming_stage(self) -> bool:
        """True while two-stage training is still in its first (priming-only) stage."""
        return (
            self.config.training_mode == "two_stage"
            and int(self.num_train_steps) < self.config.two_stage_priming_steps
        )

    def compute_loss(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """Training loss l(f(x, zeta), a) + w * l(g(k(x)), a); ``reduction="none"`` gives (B,)."""
        target = self.target_actions(batch)
        priming_stage = self.in_priming_stage()
        second_stage = self.config.training_mode == "two_stage" and not priming_stage
        action, priming_action, _ = self.model(*self.split_batch(batch), freeze_priming=second_stage)
        main_loss = self.bc_loss(action, target)
        priming_loss = self.bc_loss(priming_action, target)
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
        return reduce_loss(loss, reduction), info
