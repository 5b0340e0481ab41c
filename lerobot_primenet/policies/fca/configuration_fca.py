"""Configuration of the Fighting Copycat Agents (FCA) policy; modeling: :mod:`.modeling_fca`."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig, check_adam, check_hidden_dims


@PreTrainedConfig.register_subclass("fca")
@dataclass
class FCAConfig(HistoryBCConfig):
    """Fighting Copycat Agents (Wen et al., "Fighting Copycat Agents in Behavioral Cloning from Observation
    Histories", NeurIPS 2020).

    The history is encoded into an embedding phi (the trunk's last hidden layer). An adversary
    D(phi, a_t) predicts the previous action a_{t-1} from it. It is conditioned on the current action, so
    that only information about a_{t-1} *beyond* what a_t explains is removed. The two players have
    separate objectives:

    - adversary: minimise L_D = l(D(phi, a_t), a_{t-1}), with phi held constant;
    - encoder and policy head: minimise l(pi(phi), a_t) - `adversary_weight` * l(D(phi, a_t), a_{t-1}),
      with D's parameters held constant.

    ``forward`` returns the sum of both objectives. Each one's gradient reaches only its own player's
    parameters, so one backward pass and one optimiser step update both. The adversary is an Adam
    parameter group of its own (`adversary_lr`, `adversary_betas`), which is exactly a separate Adam; the
    other Adam options come from the shared optimizer preset. `l` is this config's `loss`, as the authors
    use one criterion for both terms.

    Defaults and their sources, in the authors' code (github.com/AlvinWen428/fighting-copycat-agents):

    - `adversary_weight=1.0`: ``imitation_learning/factory.py`` (``default_config``,
      ``policy.gan_loss_weight``). Their README's Hopper command uses 2.0
      (``policy.gan_loss_weight=2.0``).
    - `adversary_lr=2e-4`: ``factory.py`` (``optim.discriminator_lr``, equal to their policy learning
      rate). Their README's Hopper command uses 4e-4 (``optim.discriminator_lr=4e-4``), together with
      the weight 2.0: ``--policy.adversary_weight=2.0 --policy.adversary_lr=4e-4`` here.
    - `adversary_betas=(0.5, 0.999)`: ``imitation_learning/models/gan_model/__init__.py``
      (``FightCopycatPolicy``: one Adam each for the encoder, the discriminator and the policy head).
    - `adversary_hidden_dims=(300,)` with LeakyReLU(0.2): ``gan_model/gan_mlp.py`` (``Discriminator``).

    Remaining differences:

    - The embedding comes from the shared backbone used by every method, for a fair comparison. The
      authors use a 3x300 BatchNorm MLP giving a 100-d embedding (``gan_mlp.py``, ``Generator``).
    - The encoder and policy head use the shared optimizer preset; the authors' use Adam with lr 2e-4
      and betas (0.5, 0.999).
    - Their ``train_step`` steps D first and then computes the encoder's term with the updated D. Here
      both terms use the same D (simultaneous updates), because LeRobot takes one optimiser step per
      batch.
    - The preset's learning-rate schedule and gradient-norm clipping act on both groups; the clipping
      uses the norm of all gradients together.
    """

    adversary_weight: float = 1.0  # weight of the encoder's adversarial term (authors: 1.0; Hopper: 2.0)
    adversary_lr: float = 2e-4  # Adam learning rate of the adversary's parameter group
    adversary_betas: tuple[float, float] = (0.5, 0.999)
    adversary_hidden_dims: tuple[int, ...] = (300,)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.adversary_weight < 0:
            raise ValueError(f"`adversary_weight` must be >= 0, got {self.adversary_weight}.")
        check_adam("adversary_lr", self.adversary_lr, "adversary_betas", self.adversary_betas)
        check_hidden_dims("adversary_hidden_dims", self.adversary_hidden_dims)

    @property
    def action_delta_indices(self) -> list[int]:
        """a_{t-1} (the adversary's target) and a_t."""
        return [-1, 0]
