"""The fca policy (the method, its sources and its options: the config class in :mod:`.configuration_fca`)."""

import torch
from torch import Tensor
from torch.func import functional_call

from ...common.backbones import leaky_mlp
from ...common.modeling_history import HistoryPolicy, reduce_loss
from .configuration_fca import FCAConfig


class FCAPolicy(HistoryPolicy):
    """BC-OH whose history embedding is trained to hide a_{t-1} from an adversary that sees the
    embedding and a_t; adversary and encoder each minimise their own objective (see :class:`FCAConfig`)."""

    config_class = FCAConfig

    def __init__(self, config: FCAConfig, **kwargs):
        super().__init__(config, **kwargs)

    name = "fca"

    def build(self) -> None:
        cfg = self.config
        self.network = self.history_network()
        self.adversary = leaky_mlp(
            cfg.hidden_dims[-1] + cfg.action_dim, tuple(cfg.adversary_hidden_dims), cfg.action_dim
        )

    def get_optim_params(self) -> list[dict]:
        """Two Adam parameter groups: encoder and policy head (the shared preset), and the adversary (its
        own learning rate and betas: the authors' separate discriminator optimiser)."""
        cfg = self.config
        return self.param_groups_with(self.adversary, lr=cfg.adversary_lr, betas=tuple(cfg.adversary_betas))

    def predict(self, history, key):
        return self.network(history)[0]

    def adversary_loss(
        self,
        embedding: Tensor,
        previous: Tensor,
        current: Tensor,
        parameters: dict[str, Tensor] | None = None,
    ) -> Tensor:
        """Per-sample error of the adversary's a_{t-1} prediction, (B,); ``parameters`` replace the
        adversary's own (``torch.func.functional_call``)."""
        inputs = torch.cat([embedding, current], dim=-1)
        if parameters is None:
            prediction = self.adversary(inputs)
        else:
            prediction = functional_call(self.adversary, parameters, (inputs,))
        return self.bc_loss(prediction, previous)

    def compute_loss(self, batch, reduction: str = "mean"):
        previous, current = self.previous_and_current_actions(batch)
        action, hiddens = self.network(self.split_batch(batch)[0])
        embedding = hiddens[-1]
        bc = self.bc_loss(action, current)
        # The adversary's objective: the embedding is a constant to it.
        adversary = self.adversary_loss(embedding.detach(), previous, current)
        # The encoder's adversarial term, through the adversary with its parameters held constant.
        frozen = {name: p.detach() for name, p in self.adversary.named_parameters()}
        fooled = self.adversary_loss(embedding, previous, current, parameters=frozen)
        # Sum of both players' objectives; each one's gradient reaches only its own parameters.
        loss = bc + adversary - self.config.adversary_weight * fooled
        info = {"bc_loss": bc.mean().item(), "adversary_loss": adversary.mean().item()}
        return reduce_loss(loss, reduction), info
