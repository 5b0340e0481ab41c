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


ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh}
OUTPUTS = ("tanh", "clip")


class ExpertActor(nn.Module):
    """SB3's deterministic actor as a plain torch module.

    ``output="tanh"``: SAC / TD3, the head is squashed by tanh and mapped to the action bounds.
    ``output="clip"``: PPO, the head is the Gaussian mean, clipped to the bounds (as SB3's ``predict``).
    ``obs_clip`` > 0 applies SB3's ``VecNormalize`` observation statistics first (buffers ``obs_mean`` /
    ``obs_var``), so the exported actor takes raw observations.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        net_arch: list[int],
        low: list[float],
        high: list[float],
        activation: str = "relu",
        output: str = "tanh",
        obs_clip: float = 0.0,
        obs_epsilon: float = 1e-8,
    ):
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"Unknown expert activation {activation!r}; choose one of {list(ACTIVATIONS)}.")
        if output not in OUTPUTS:
            raise ValueError(f"Unknown expert output {output!r}; choose one of {list(OUTPUTS)}.")
        layers: list[nn.Module] = []
        previous = obs_dim
        for size in net_arch:
            layers += [nn.Linear(previous, size), ACTIVATIONS[activation]()]
            previous = size
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(previous, action_dim)
        self.output, self.obs_clip, self.obs_epsilon = output, float(obs_clip), float(obs_epsilon)
        self.register_buffer("low", torch.tensor(low, dtype=torch.float32))
        self.register_buffer("high", torch.tensor(high, dtype=torch.float32))
        if self.obs_clip > 0:
            self.register_buffer("obs_mean", torch.zeros(obs_dim))
            self.register_buffer("obs_var", torch.ones(obs_dim))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if self.obs_clip > 0:
            obs = (obs - self.obs_mean) / torch.sqrt(self.obs_var + self.obs_epsilon)
            obs = obs.clamp(-self.obs_clip, self.obs_clip)
        out = self.head(self.body(obs))
        if self.output == "clip":
            return torch.maximum(torch.minimum(out, self.high), self.low)
        return self.low + 0.5 * (torch.tanh(out) + 1.0) * (self.high - self.low)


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

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3's policy interface (always deterministic), so ``evaluate_policy`` runs it."""
        return self(observation), None

    @classmethod
    def load(cls, path: str | Path) -> Expert:
        """Load ``<path>.safetensors`` + ``<path>.json`` (``path`` without suffix, or either file)."""
        stem = Path(path).with_suffix("") if Path(path).suffix in (".json", ".safetensors") else Path(path)
        card_path, weights_path = stem.with_suffix(".json"), stem.with_suffix(".safetensors")
        if not card_path.exists() or not weights_path.exists():
            raise FileNotFoundError(f"Expert files {card_path} and {weights_path} are both needed.")
        card = json.loads(card_path.read_text())
        actor = ExpertActor(**card["actor"])
        actor.load_state_dict(load_file(weights_path))
        return cls(actor, card)

    @property
    def env_kwargs(self) -> dict:
        """Keyword arguments of ``gym.make(env_id, ...)`` the expert was trained with (e.g. no contact
        forces in Ant's observation)."""
        return dict(self.card.get("env_kwargs", {}))

    @classmethod
    def shipped(cls, name: str) -> Expert:
        """An expert shipped inside the package, by name: ``Expert.shipped("Hopper-v5-ppo")``; a bare
        task id (``"Hopper-v5"``) names that task's SAC expert."""
        available = list_shipped()
        if name not in available:
            raise ValueError(f"No shipped expert named {name!r}; shipped: {sorted(available)}.")
        return cls.load(available[name])


def list_shipped() -> dict[str, Path]:
    """{name: path stem} of the experts shipped in the package (the name is the file's stem)."""
    folder = resources.files(SHIPPED_DIR)
    return {
        entry.name.removesuffix(".json"): Path(str(entry)).with_suffix("")
        for entry in folder.iterdir()
        if entry.name.endswith(".json")
    }


def export_sb3_actor(model, env, card: dict, stem: str | Path, obs_normalizer=None) -> Expert:
    """Copy an SB3 SAC / TD3 / PPO model's deterministic actor into an :class:`ExpertActor` and save it.

    ``obs_normalizer``: the ``VecNormalize`` wrapper the model was trained in, if any; its observation
    statistics are copied into the actor.
    """
    policy = model.policy
    if hasattr(policy, "actor_state"):  # sbx (JAX) SAC / TD3: Dense layers -> tanh
        return _export_sbx_actor(model, env, card, stem, obs_normalizer)
    if hasattr(policy, "action_net"):  # PPO: mlp_extractor.policy_net -> action_net (Gaussian mean)
        modules, output = list(policy.mlp_extractor.policy_net) + [policy.action_net], "clip"
    elif hasattr(policy.actor, "latent_pi"):  # SAC: latent_pi MLP -> mu -> tanh
        modules, output = list(policy.actor.latent_pi) + [policy.actor.mu], "tanh"
    else:  # TD3: mu = MLP ending in tanh
        modules, output = list(policy.actor.mu), "tanh"
    linears = [m for m in modules if isinstance(m, nn.Linear)]
    hidden = modules[: modules.index(linears[-1])]  # TD3's trailing tanh is the output squash
    activations = {name for name, kind in ACTIVATIONS.items() for m in hidden if isinstance(m, kind)}
    if len(activations) > 1:
        raise ValueError(f"Cannot export an actor that mixes activations {sorted(activations)}.")
    arch = {
        "obs_dim": int(env.observation_space.shape[0]),
        "action_dim": int(env.action_space.shape[0]),
        "net_arch": [lin.out_features for lin in linears[:-1]],
        "low": env.action_space.low.astype(float).tolist(),
        "high": env.action_space.high.astype(float).tolist(),
        "activation": activations.pop() if activations else "relu",
        "output": output,
    }
    if obs_normalizer is not None and obs_normalizer.norm_obs:
        arch.update(obs_clip=float(obs_normalizer.clip_obs), obs_epsilon=float(obs_normalizer.epsilon))
    actor = ExpertActor(**arch)
    targets = [m for m in actor.body if isinstance(m, nn.Linear)] + [actor.head]
    for target, source in zip(targets, linears, strict=True):
        target.load_state_dict(source.state_dict())
    return _save_actor(actor, arch, card, stem, obs_normalizer)


def _export_sbx_actor(model, env, card: dict, stem: str | Path, obs_normalizer=None) -> Expert:
    """sbx's actors (flax): ``Dense_0 .. Dense_{n-1}`` hidden layers and ``Dense_n`` the action head,
    squashed by tanh; SAC's has one more, ``Dense_{n+1}`` the log-std (unused by the deterministic action)."""
    params = model.policy.actor_state.params["params"]
    names = sorted(params, key=lambda name: int(name.split("_")[-1]))
    if type(model).__name__ == "SAC":
        names = names[:-1]
    dense = [params[name] for name in names]
    activation = model.policy.activation_fn.__name__
    arch = {
        "obs_dim": int(env.observation_space.shape[0]),
        "action_dim": int(env.action_space.shape[0]),
        "net_arch": [int(np.asarray(layer["kernel"]).shape[1]) for layer in dense[:-1]],
        "low": env.action_space.low.astype(float).tolist(),
        "high": env.action_space.high.astype(float).tolist(),
        "activation": activation,
        "output": "tanh",
    }
    if obs_normalizer is not None and obs_normalizer.norm_obs:
        arch.update(obs_clip=float(obs_normalizer.clip_obs), obs_epsilon=float(obs_normalizer.epsilon))
    actor = ExpertActor(**arch)
    targets = [m for m in actor.body if isinstance(m, nn.Linear)] + [actor.head]
    for target, layer in zip(targets, dense, strict=True):
        target.weight.data.copy_(torch.as_tensor(np.asarray(layer["kernel"]).T.copy()))
        target.bias.data.copy_(torch.as_tensor(np.asarray(layer["bias"]).copy()))
    return _save_actor(actor, arch, card, stem, obs_normalizer)


def _save_actor(actor: ExpertActor, arch: dict, card: dict, stem: str | Path, obs_normalizer) -> Expert:
    if actor.obs_clip > 0:
        actor.obs_mean.copy_(torch.as_tensor(obs_normalizer.obs_rms.mean, dtype=torch.float32))
        actor.obs_var.copy_(torch.as_tensor(obs_normalizer.obs_rms.var, dtype=torch.float32))
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    save_file(
        {k: v.contiguous() for k, v in actor.state_dict().items()}, str(stem.with_suffix(".safetensors"))
    )
    card = {**card, "actor": arch}
    stem.with_suffix(".json").write_text(json.dumps(card, indent=2))
    return Expert(actor, card)
