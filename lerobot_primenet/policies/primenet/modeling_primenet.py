"""PrimeNet policy (Wen et al., ICML 2022, section 3.2; MuJoCo architecture of appendix G).

    zeta  = g(k(x))                      priming module, sees only the key input (default x_t)
    a_hat = f(x, sg(zeta))               main module, sees the full history plus the priming variable
    loss  = l(a_hat, a) + w * l(zeta, a)

Options (documented on the config): g on f's own encoder and trunk (``share_encoder``), relu(zeta) into f
(``zeta_activation``), no stop-gradient (the authors' released code); ``residual``: a_hat = zeta + f(x, zeta).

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


def pad_to_stack(frames: dict[str, Tensor], n_frames: int) -> dict[str, Tensor]:
    """(B, K, ...) windows -> (B, n_frames, ...), the oldest frame repeated at the front (as LeRobotDataset
    pads a window at an episode's start): the key input through an encoder built for the full stack."""
    padded = {}
    for name, window in frames.items():
        missing = n_frames - window.shape[1]
        if missing < 0:
            raise ValueError(
                f"`{name}` has {window.shape[1]} key frames, more than the {n_frames}-frame stack."
            )
        front = window[:, :1].expand(-1, missing, *window.shape[2:])
        padded[name] = torch.cat([front, window], dim=1)
    return padded


class PrimeNetModel(nn.Module):
    """The two networks: priming module g and main module f, built from the plugin's shared backbones.

    With ``share_encoder`` g is only a linear head (``priming_head``) on f's encoder and trunk; otherwise
    it is a network of its own (``priming``). With ``residual`` f's last layer starts at zero.
    """

    def __init__(self, config: PrimeNetConfig):
        super().__init__()
        self.config = config
        n_key, n_hist = len(config.key_frame_indices), config.n_obs_steps
        common = config.backbone_kwargs()
        # g is built before f, so that a seed gives g the same initial weights as key-input-only's network
        if not config.share_encoder:
            self.priming = PolicyNetwork(
                n_frames=n_key if config.priming_input == "key" else n_hist, **common
            )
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
        if config.share_encoder:  # g = its own head on f's encoder and trunk
            trunk_dim = config.hidden_dims[-1] if config.hidden_dims else self.main.encoder.out_dim
            self.priming_head = nn.Linear(trunk_dim, config.action_dim)
        if config.residual:  # the correction starts at zero: the first action is the prime itself
            nn.init.zeros_(self.main.final_layer().weight)
            nn.init.zeros_(self.main.final_layer().bias)

    def prime(self, history: dict[str, Tensor], key: dict[str, Tensor]) -> tuple[Tensor, list[Tensor]]:
        """g's action and hidden activations: g(k(x)) (or g(x) with ``priming_input="history"``)."""
        cfg = self.config
        if cfg.share_encoder:
            features, hiddens = self.main.trunk_features(pad_to_stack(key, cfg.n_obs_steps))
            return self.priming_head(features), hiddens
        return self.priming(key if cfg.priming_input == "key" else history)

    def final_action(self, history: dict[str, Tensor], key: dict[str, Tensor], zeta: Tensor) -> Tensor:
        """f's action for the priming variable ``zeta`` (as g gives it): stop-gradient, the activation,
        f, and for residual priming zeta + f's correction."""
        cfg = self.config
        if cfg.stop_gradient:
            zeta = zeta.detach()
        fed = torch.relu(zeta) if cfg.zeta_activation == "relu" else zeta
        action, _ = self.main(key if cfg.main_input == "key" else history, fed)
        return zeta + action if cfg.residual else action

    def forward(
        self, history: dict[str, Tensor], key: dict[str, Tensor], freeze_priming: bool = False
    ) -> tuple[Tensor, Tensor, Tensor]:
        """Return (final action f(x, zeta), priming action g(k(x)), zeta as g gives it).

        ``history`` and ``key`` map feature keys to (B, T, ...) and (B, K, ...) windows.
        ``freeze_priming`` runs g without gradients (second stage of two-stage training).
        """
        with torch.set_grad_enabled(torch.is_grad_enabled() and not freeze_priming):
            priming_action, priming_hiddens = self.prime(history, key)
        zeta = {
            "output": priming_action,
            "early_feature": priming_hiddens[0],
            "late_feature": priming_hiddens[-1],
        }[self.config.zeta_source]
        return self.final_action(history, key, zeta), priming_action, zeta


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
        """The acting module's action: f(x, zeta), or g alone with ``inference="priming"``."""
        if self.config.inference == "priming":
            return self.model.prime(history, key)[0]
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
        elif self.config.priming_loss_weight == 1.0:  # the same numbers as w * l, one autograd node fewer
            loss = main_loss + priming_loss
        else:
            loss = main_loss + self.config.priming_loss_weight * priming_loss
        if self.training and torch.is_grad_enabled():
            self.num_train_steps.add_(1)  # in place: no module attribute set per step
        info = {  # read off the graph: logging adds no autograd work
            "main_loss": main_loss.detach().mean().item(),
            "priming_loss": priming_loss.detach().mean().item(),
            "priming_stage": float(priming_stage),
        }
        return reduce_loss(loss, reduction), info
