"""Train a fully observed MuJoCo expert with stable-baselines3, resumably.

    primenet-train-expert --env=Hopper-v5 --algo=sac --total_steps=300000
    primenet-train-expert --env=Hopper-v5 --algo=ppo --preset=zoo --total_steps=1000000

(``python -m lerobot_primenet.experts.train`` is the same command; ``--config_path`` reads the fields
from a file.)

A run directory (default ``eval/runs/experts/<env>-<algo>-s<seed>``) holds ``checkpoint.zip`` plus
the replay buffer, written every ``--checkpoint_every`` steps; running the same command again resumes
from it, so an interrupted training continues where it stopped. Every
``--eval_every`` steps the deterministic policy is evaluated and a row is appended to
``learning_curve.csv`` (plotted to ``learning_curve.png``). At the end the policy weights alone are
exported as ``expert.safetensors`` + ``expert.json`` (the card: algorithm, steps, seed, wall time,
20-episode return, actor architecture); ``--ship=true`` also copies them into the package. Because SAC's
return can drop between evaluations (Hopper), the best-evaluated actor is kept as ``best_expert`` and
the better of it and the final actor over the 20 held-out episodes is the one exported.

``--preset=zoo`` takes rl-baselines3-zoo's tuned hyper-parameters for the task (PPO: observation and
reward normalisation with ``VecNormalize``, whose observation statistics are baked into the exported
actor). ``--env_kwargs`` goes to ``gym.make``, e.g. ``{"include_cfrc_ext_in_observation": false}`` for
Ant without contact forces; the card records it, and the recorder builds the env the same way.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import draccus
import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from torch import nn
from tqdm import tqdm

from .expert import Expert, export_sb3_actor

SHIPPED = Path(__file__).parent / "shipped"
ALGOS = {"sac": SAC, "td3": TD3, "ppo": PPO}
# sbx (stable-baselines3 in JAX, the `experts-jax` extra): the same algorithms, several times faster on CPU
SBX_ALGOS = {"sbx_sac": "SAC", "sbx_td3": "TD3"}
# TD3's Gaussian exploration noise on MuJoCo (rl-baselines3-zoo's td3.yml: normal, std 0.1)
ZOO_TD3_NOISE_STD = 0.1


def algorithm_class(algo: str):
    """The SB3 (or sbx) algorithm class named ``algo``."""
    if algo in ALGOS:
        return ALGOS[algo]
    if algo in SBX_ALGOS:
        try:
            import sbx
        except ImportError as e:
            raise ImportError(
                f"algo={algo!r} needs sbx: pip install 'lerobot_policy_primenet[experts-jax]'."
            ) from e
        return getattr(sbx, SBX_ALGOS[algo])
    raise ValueError(f"Unknown algo {algo!r}; choose one of {sorted(ALGOS) + list(SBX_ALGOS)}.")


def action_noise(args: ExpertArgs, env):
    """TD3's exploration noise (None for the other algorithms, or with ``action_noise_std`` 0)."""
    if args.algo not in ("td3", "sbx_td3"):
        return None
    std = ZOO_TD3_NOISE_STD if args.action_noise_std is None else args.action_noise_std
    if std <= 0:
        return None
    dim = env.action_space.shape[0]
    return NormalActionNoise(mean=np.zeros(dim), sigma=std * np.ones(dim))


ACTIVATION_FNS = {"relu": nn.ReLU, "tanh": nn.Tanh}

# rl-baselines3-zoo's tuned PPO settings (hyperparams/ppo.yml, the gym v3 tasks; Ant's entry there is
# commented out as untuned, so Ant takes HalfCheetah's network with Ant's listed optimiser settings).
_ZOO_PPO_NET = {
    "log_std_init": -2,
    "ortho_init": False,
    "activation_fn": "relu",
    "net_arch": {"pi": [256, 256], "vf": [256, 256]},
}
ZOO_PRESETS = {
    ("ppo", "Hopper"): {
        "normalize": True,
        "kwargs": {
            "batch_size": 32,
            "n_steps": 512,
            "gamma": 0.999,
            "learning_rate": 9.80828e-05,
            "ent_coef": 0.00229519,
            "clip_range": 0.2,
            "n_epochs": 5,
            "gae_lambda": 0.99,
            "max_grad_norm": 0.7,
            "vf_coef": 0.835671,
            "policy_kwargs": _ZOO_PPO_NET,
        },
    },
    ("ppo", "HalfCheetah"): {
        "normalize": True,
        "kwargs": {
            "batch_size": 64,
            "n_steps": 512,
            "gamma": 0.98,
            "learning_rate": 2.0633e-05,
            "ent_coef": 0.000401762,
            "clip_range": 0.1,
            "n_epochs": 20,
            "gae_lambda": 0.92,
            "max_grad_norm": 0.8,
            "vf_coef": 0.58096,
            "policy_kwargs": _ZOO_PPO_NET,
        },
    },
    ("ppo", "Ant"): {
        "normalize": True,
        "kwargs": {
            "batch_size": 32,
            "n_steps": 512,
            "gamma": 0.98,
            "learning_rate": 1.90609e-05,
            "ent_coef": 4.9646e-07,
            "clip_range": 0.1,
            "n_epochs": 10,
            "gae_lambda": 0.8,
            "max_grad_norm": 0.6,
            "vf_coef": 0.677239,
            "policy_kwargs": _ZOO_PPO_NET,
        },
    },
}


@dataclass
class ExpertArgs:
    """Hyper-parameters of one expert run (defaults: SB3 / rl-zoo settings for MuJoCo)."""

    env: str = "Hopper-v5"  # fully observed gymnasium MuJoCo task
    algo: str = "sac"  # one of sac, td3, ppo, sbx_sac, sbx_td3 (JAX)
    env_kwargs: dict = field(
        default_factory=dict
    )  # gym.make kwargs, e.g. {"include_cfrc_ext_in_observation": false}
    preset: str = ""  # "zoo": rl-baselines3-zoo's tuned settings for (algo, task); "" = SB3 defaults
    normalize: bool = False  # VecNormalize observations and rewards (the zoo preset turns it on for PPO)
    seed: int = 0  # seeds the env, the algorithm and torch
    total_steps: int = 300_000  # environment steps to train for
    learning_starts: int = 10_000  # random-action warm-up steps (off-policy algorithms)
    # std of TD3's Gaussian exploration noise (td3, sbx_td3); None = rl-zoo's 0.1, 0 = none
    action_noise_std: float | None = None
    eval_every: int = 10_000  # steps between deterministic evaluations (learning-curve rows)
    eval_episodes: int = 5  # episodes per learning-curve evaluation
    final_eval_episodes: int = 20  # episodes of the final evaluation written to the card
    checkpoint_every: int = 25_000  # steps between resumable checkpoints (model + replay buffer)
    run_dir: str = ""  # default: eval/runs/experts/<env>-<algo>-s<seed>
    torch_threads: int = 1  # one thread each, so two trainings can share the 2 cores
    extra: dict = field(default_factory=dict)  # algorithm kwargs, e.g. {"learning_rate": 3e-4}
    ship: bool = (
        False  # also copy the exported actor + card into the package (lerobot_primenet/experts/shipped)
    )


def task_family(env_id: str) -> str:
    """``Hopper-v5`` -> ``Hopper``."""
    return env_id.split("-v")[0].split("/")[-1]


def resolve_preset(args: ExpertArgs) -> tuple[dict, bool]:
    """(algorithm kwargs, normalize) after applying ``args.preset``; ``args.extra`` wins over the preset."""
    if args.preset not in ("", "zoo"):
        raise ValueError(f"Unknown preset {args.preset!r}; choose 'zoo' or ''.")
    kwargs, normalize = {}, args.normalize
    if args.preset == "zoo":
        key = (args.algo, task_family(args.env))
        if key not in ZOO_PRESETS:
            raise ValueError(f"No zoo preset for {key}; presets: {sorted(ZOO_PRESETS)}.")
        kwargs, normalize = json.loads(json.dumps(ZOO_PRESETS[key]["kwargs"])), True
    kwargs.update(args.extra)
    policy_kwargs = dict(kwargs.get("policy_kwargs", {}))
    if isinstance(policy_kwargs.get("activation_fn"), str):
        policy_kwargs["activation_fn"] = ACTIVATION_FNS[policy_kwargs["activation_fn"]]
    if policy_kwargs:
        kwargs["policy_kwargs"] = policy_kwargs
    return kwargs, normalize


def evaluate(
    act, env_id: str, episodes: int, seed: int, env_kwargs: dict | None = None
) -> tuple[float, float]:
    """Mean and std of the return of ``act`` (an SB3 model, deterministic, or any obs -> action
    callable such as an exported :class:`Expert`) over ``episodes`` seeded episodes."""
    if hasattr(act, "predict"):
        model = act
        act = lambda obs: model.predict(obs, deterministic=True)[0]  # noqa: E731
    env = gym.make(env_id, **(env_kwargs or {}))
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done, total = False, 0.0
        while not done:
            action = act(obs)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return float(np.mean(returns)), float(np.std(returns))


class ProgressCheckpointEval(BaseCallback):
    """tqdm progress, periodic evaluation to CSV and periodic resumable checkpoints."""

    def __init__(self, args: ExpertArgs, run_dir: Path, wall_offset: float):
        super().__init__()
        self.args, self.run_dir = args, run_dir
        self.wall_offset, self.start = wall_offset, time.time()
        self.bar: tqdm | None = None
        best = run_dir / "best_expert.json"
        self.best = json.loads(best.read_text())["eval5_return_mean"] if best.exists() else -float("inf")

    def wall_time(self) -> float:
        return self.wall_offset + time.time() - self.start

    def _on_training_start(self) -> None:
        self.bar = tqdm(
            total=self.args.total_steps,
            initial=self.num_timesteps,
            desc=self.args.env,
            unit="step",
            mininterval=10,
        )

    def _on_step(self) -> bool:
        self.bar.update(self.model.n_envs)
        step = self.num_timesteps
        if step % self.args.eval_every == 0:
            # The exported actor is what gets shipped, normalisation included: evaluate exactly that.
            current = export(self.model, self.args, {"steps": step}, self.run_dir / "current_expert")
            mean, std = evaluate(
                current, self.args.env, self.args.eval_episodes, seed=10_000, env_kwargs=self.args.env_kwargs
            )
            with open(self.run_dir / "learning_curve.csv", "a", newline="") as f:
                csv.writer(f).writerow([step, f"{mean:.2f}", f"{std:.2f}", f"{self.wall_time():.1f}"])
            self.bar.set_postfix(eval_return=f"{mean:.0f}")
            plot_learning_curve(self.run_dir)
            if mean > self.best:  # SAC on Hopper is unstable: keep the best evaluated actor
                self.best = mean
                card = {"steps": step, "eval5_return_mean": mean}
                export(self.model, self.args, card, self.run_dir / "best_expert")
        if step % self.args.checkpoint_every == 0:
            save_checkpoint(self.model, self.run_dir, step, self.wall_time())
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


def export(model, args: ExpertArgs, card: dict, stem: Path) -> Expert:
    """Export the model's deterministic actor (with its observation normalisation) under ``stem``."""
    vec = model.get_env()
    normalizer = vec if isinstance(vec, VecNormalize) else None
    card = {"env": args.env, "env_kwargs": args.env_kwargs, "algo": args.algo, **card}
    return export_sb3_actor(model, gym.make(args.env, **args.env_kwargs), card, stem, normalizer)


def save_checkpoint(model, run_dir: Path, step: int, wall_time: float) -> None:
    """Write model + replay buffer (or normalisation statistics) atomically enough: the state file is
    written last."""
    model.save(run_dir / "checkpoint.zip")
    if hasattr(model, "replay_buffer"):
        model.save_replay_buffer(run_dir / "replay_buffer.pkl")
    if isinstance(model.get_env(), VecNormalize):
        model.get_env().save(str(run_dir / "vec_normalize.pkl"))
    (run_dir / "state.json").write_text(json.dumps({"steps": step, "wall_time_s": wall_time}))


def plot_learning_curve(run_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.reader(open(run_dir / "learning_curve.csv")))
    if not rows:
        return
    steps, means, stds = (np.array([float(r[i]) for r in rows]) for i in range(3))
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(steps, means)
    ax.fill_between(steps, means - stds, means + stds, alpha=0.3)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("deterministic return")
    ax.set_title(run_dir.name)
    fig.tight_layout()
    fig.savefig(run_dir / "learning_curve.png", dpi=100)
    plt.close(fig)


def train(args: ExpertArgs) -> Path:
    torch.set_num_threads(args.torch_threads)
    run_dir = Path(args.run_dir or f"eval/runs/experts/{args.env}-{args.algo}-s{args.seed}")
    run_dir.mkdir(parents=True, exist_ok=True)
    algo = algorithm_class(args.algo)
    kwargs, normalize = resolve_preset(args)
    env = DummyVecEnv([lambda: gym.make(args.env, **args.env_kwargs)])
    env.seed(args.seed)
    state_file = run_dir / "state.json"
    wall_offset = 0.0
    if state_file.exists() and (run_dir / "checkpoint.zip").exists():
        state = json.loads(state_file.read_text())
        if normalize:
            env = VecNormalize.load(str(run_dir / "vec_normalize.pkl"), env)
        model = algo.load(run_dir / "checkpoint.zip", env=env)
        model.action_noise = action_noise(args, env)
        if hasattr(model, "replay_buffer") and (run_dir / "replay_buffer.pkl").exists():
            model.load_replay_buffer(run_dir / "replay_buffer.pkl")
        wall_offset = state["wall_time_s"]
        # Drop learning-curve rows written after the checkpoint (they would be repeated).
        curve = run_dir / "learning_curve.csv"
        if curve.exists():
            rows = [r for r in csv.reader(open(curve)) if int(float(r[0])) <= state["steps"]]
            with open(curve, "w", newline="") as f:
                csv.writer(f).writerows(rows)
        print(f"resuming {run_dir} from step {model.num_timesteps}")
    else:
        if args.algo != "ppo":  # off-policy
            kwargs.setdefault("learning_starts", args.learning_starts)
            kwargs.setdefault("buffer_size", args.total_steps)  # keep every transition, no bigger
        if normalize:
            env = VecNormalize(env, gamma=kwargs.get("gamma", 0.99))
        kwargs.setdefault("action_noise", action_noise(args, env))
        model = algo("MlpPolicy", env, seed=args.seed, verbose=0, **kwargs)
        (run_dir / "args.json").write_text(json.dumps(asdict(args), indent=2))
    remaining = args.total_steps - model.num_timesteps
    callback = ProgressCheckpointEval(args, run_dir, wall_offset)
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=callback, reset_num_timesteps=False)
        save_checkpoint(model, run_dir, model.num_timesteps, callback.wall_time())
    # Candidates: the final actor and the best-evaluated snapshot; the better one over
    # `final_eval_episodes` held-out seeds is exported (and shipped with --ship).
    final = export(model, args, {"steps": int(model.num_timesteps)}, run_dir / "final_expert")
    candidates = {"final": final}
    if (run_dir / "best_expert.json").exists():
        candidates["best_snapshot"] = Expert.load(run_dir / "best_expert")
    scores = {
        name: evaluate(e, args.env, args.final_eval_episodes, seed=20_000, env_kwargs=args.env_kwargs)
        for name, e in candidates.items()
    }
    chosen = max(scores, key=lambda name: scores[name][0])
    mean, std = scores[chosen]
    card = {
        "env": args.env,
        "env_kwargs": args.env_kwargs,
        "algo": args.algo,
        "steps": int(candidates[chosen].card["steps"]),
        "seed": args.seed,
        "wall_time_s": round(json.loads(state_file.read_text())["wall_time_s"], 1),
        "eval_episodes": args.final_eval_episodes,
        "eval_return_mean": round(mean, 1),
        "eval_return_std": round(std, 1),
        "selected_from": {
            name: {"steps": int(candidates[name].card["steps"]), "eval_return_mean": round(m, 1)}
            for name, (m, _) in scores.items()
        },
        "hyperparameters": {**asdict(args), "run_dir": str(run_dir)},
        "stable_baselines3": __import__("stable_baselines3").__version__,
    }
    shipped_name = args.env if args.algo == "sac" and not args.env_kwargs else f"{args.env}-{args.algo}"
    stems = [run_dir / "expert"] + ([SHIPPED / shipped_name] if args.ship else [])
    for stem in stems:
        save_expert(candidates[chosen], card, stem)
    print(json.dumps(card, indent=2))
    return run_dir


def save_expert(expert: Expert, card: dict, stem: Path) -> None:
    """Write an expert's actor weights and its card (the architecture stays as exported)."""
    from safetensors.torch import save_file

    stem.parent.mkdir(parents=True, exist_ok=True)
    save_file(
        {k: v.contiguous() for k, v in expert.actor.state_dict().items()},
        str(stem.with_suffix(".safetensors")),
    )
    stem.with_suffix(".json").write_text(json.dumps({**card, "actor": expert.card["actor"]}, indent=2))


def parse_args(argv: list[str] | None = None) -> ExpertArgs:
    return draccus.parse(ExpertArgs, args=argv)


def main(argv: list[str] | None = None) -> None:
    train(parse_args(argv))


if __name__ == "__main__":
    main()
