"""Queryable experts: a deterministic actor network that labels any true (fully observed) state.

Experts are trained with stable-baselines3 (:mod:`lerobot_primenet.experts.train`), but only their
actor is shipped: ``<name>.safetensors`` (weights) and ``<name>.json`` (card: env, algorithm, steps,
seed, wall time, evaluation return, and the architecture needed to rebuild the actor). Loading needs
torch only, not stable-baselines3.

Shapes: observation (obs_dim,) or (B, obs_dim) -> action (action_dim,) or (B, action_dim), in the
env's action bounds.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from torch import nn

SHIPPED_DIR = "lerobot_primenet.experts.shipped"


class ExpertActor(nn.Module):
    """SB3's deterministic actor: MLP -> tanh (SAC: mu then tanh; TD3: tanh output) -> action bounds."""

    def __init__(
        self, obs_dim: int, action_dim: int, net_arch: list[int], low: list[float], high: list[float]
    ):
        super().__init__()
        layers: list[nn.Module] = []
        previous = obs_dim
        for size in net_arch:
            layers += [nn.Linear(previous, size), nn.ReLU()]
            previous = size
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(previous, action_dim)
        self.register_buffer("low", torch.tensor(low, dtype=torch.float32))
        self.register_buffer("high", torch.tensor(high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        squashed = torch.tanh(self.head(self.body(obs)))
        return self.low + 0.5 * (squashed + 1.0) * (self.high - self.low)


class Expert:
    """A shipped or exported expert; call it on true states to get expert actions (DAgger labels)."""

    def __init__(self, actor: ExpertActor, card: dict):
        self.actor = actor.eval()
        self.card = card

    @property
    def env_id(self) -> str:
        return self.card["env"]

    @torch.no_grad()
    def __call__(self, true_observation: np.ndarray) -> np.ndarray:
        obs = torch.as_tensor(np.asarray(true_observation, dtype=np.float32))
        action = self.actor(obs.unsqueeze(0) if obs.ndim == 1 else obs)
        action = action.numpy()
        return action[0] if np.ndim(true_observation) == 1 else action

    @classmethod
    def load(cls, path: str | Path) -> Expert:
        """Load ``<path>.safetensors`` + ``<path>.json`` (``path`` without suffix, or either file)."""
        stem = Path(path).with_suffix("") if Path(path).suffix in (".json", ".safetensors") else Path(path)
        card_path, weights_path = stem.with_suffix(".json"), stem.with_suffix(".safetensors")
        if not card_path.exists() or not weights_path.exists():
            raise FileNotFoundError(f"Expert files {card_path} and {weights_path} are both needed.")
        card = json.loads(card_path.read_text())
        arch = card["actor"]
        actor = ExpertActor(arch["obs_dim"], arch["action_dim"], arch["net_arch"], arch["low"], arch["high"])
        actor.load_state_dict(load_file(weights_path))
        return cls(actor, card)

    @classmethod
    def shipped(cls, env_id: str) -> Expert:
        """The expert shipped inside the package for a task, e.g. ``Expert.shipped("Hopper-v5")``."""
        available = list_shipped()
        if env_id not in available:
            raise ValueError(f"No shipped expert for {env_id!r}; shipped: {sorted(available)}.")
        return cls.load(available[env_id])


def list_shipped() -> dict[str, Path]:
    """{env id: path stem} of the experts shipped in the package."""
    folder = resources.files(SHIPPED_DIR)
    out = {}
    for entry in folder.iterdir():
        if entry.name.endswith(".json"):
            card = json.loads(entry.read_text())
            out[card["env"]] = Path(str(entry)).with_suffix("")
    return out


def export_sb3_actor(model, env, card: dict, stem: str | Path) -> Expert:
    """Copy an SB3 SAC/TD3 model's deterministic actor into an :class:`ExpertActor` and save it."""
    policy = model.policy
    actor_sb3 = policy.actor
    if hasattr(actor_sb3, "latent_pi"):  # SAC: latent_pi MLP -> mu -> tanh
        linears = [m for m in actor_sb3.latent_pi if isinstance(m, nn.Linear)] + [actor_sb3.mu]
    else:  # TD3: mu = MLP ending in tanh
        linears = [m for m in actor_sb3.mu if isinstance(m, nn.Linear)]
    net_arch = [lin.out_features for lin in linears[:-1]]
    arch = {
        "obs_dim": int(env.observation_space.shape[0]),
        "action_dim": int(env.action_space.shape[0]),
        "net_arch": net_arch,
        "low": env.action_space.low.astype(float).tolist(),
        "high": env.action_space.high.astype(float).tolist(),
    }
    actor = ExpertActor(**arch)
    targets = [m for m in actor.body if isinstance(m, nn.Linear)] + [actor.head]
    for target, source in zip(targets, linears, strict=True):
        target.load_state_dict(source.state_dict())
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    save_file(
        {k: v.contiguous() for k, v in actor.state_dict().items()}, str(stem.with_suffix(".safetensors"))
    )
    card = {**card, "actor": arch}
    stem.with_suffix(".json").write_text(json.dumps(card, indent=2))
    return Expert(actor, card)
