"""Train a fully observed MuJoCo expert with stable-baselines3, resumably.

    primenet-train-expert --env=Hopper-v5 --algo=sac --total_steps=300000
    primenet-train-expert --env=Hopper-v5 --algo=ppo --preset=zoo --total_steps=1000000

(``python -m lerobot_primenet.experts.train`` is the same command; ``--config_path`` reads the fields
from a file.)

A run directory (default ``eval/runs/experts/<env>-<algo>-s<seed>``) holds the last resumable checkpoint
under ``checkpoints/`` (stable-baselines3's ``CheckpointCallback``: model, replay buffer, ``VecNormalize``
statistics), written every ``--checkpoint_every`` steps; running the same command again resumes from it,
so an interrupted training continues where it stopped. Every ``--eval_every`` steps SB3's
``EvalCallback`` evaluates the deterministic policy and a row is appended to ``learning_curve.csv``
(plotted to ``learning_curve.png``). At the end the policy weights alone are exported as
``expert.safetensors`` + ``expert.json`` (the card: algorithm, steps, seed, wall time, 20-episode return,
actor architecture); ``--ship=true`` also copies them into the package. Because SAC's return can drop
between evaluations (Hopper), the best-evaluated actor is kept as ``best_expert`` and the better of it and
the final actor over the 20 held-out episodes is the one exported.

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
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from torch import nn
from tqdm import tqdm

from ..common.provenance import environment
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
    """Mean and std of the deterministic return of ``act`` (an SB3 model or an exported :class:`Expert`)
    over ``episodes`` episodes of an env seeded with ``seed``."""
    env = DummyVecEnv([lambda: Monitor(gym.make(env_id, **(env_kwargs or {})))])
    env.seed(seed)
    mean, std = evaluate_policy(act, env, n_eval_episodes=episodes, deterministic=True)
    env.close()
    return float(mean), float(std)


class Progress(BaseCallback):
    """A tqdm bar over the run's total steps (a resumed run starts where it stopped)."""

    def __init__(self, args: ExpertArgs):
        super().__init__()
        self.args = args
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        total, desc = self.args.total_steps, self.args.env
        self.bar = tqdm(total=total, initial=self.num_timesteps, desc=desc, unit="step", mininterval=10)

    def _on_step(self) -> bool:
        self.bar.update(self.model.n_envs)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class WallClock:
    """Training wall time, across resumes."""

    def __init__(self, offset: float):
        self.offset, self.start = offset, time.time()

    def __call__(self) -> float:
        return self.offset + time.time() - self.start


class LearningCurveRow(BaseCallback):
    """After each of ``EvalCallback``'s evaluations: a row of ``learning_curve.csv`` (step, mean, std,
    wall time) and the plot."""

    def __init__(self, run_dir: Path, clock: WallClock, progress: Progress):
        super().__init__()
        self.run_dir, self.clock, self.progress = run_dir, clock, progress

    def _on_step(self) -> bool:
        returns = self.parent.evaluations_results[-1]
        mean, std = float(np.mean(returns)), float(np.std(returns))
        with open(self.run_dir / "learning_curve.csv", "a", newline="") as f:
            csv.writer(f).writerow([self.num_timesteps, f"{mean:.2f}", f"{std:.2f}", f"{self.clock():.1f}"])
        self.progress.bar.set_postfix(eval_return=f"{mean:.0f}")
        plot_learning_curve(self.run_dir)
        return True


class ExportBest(BaseCallback):
    """On ``EvalCallback``'s new best: export that actor as ``best_expert`` (SAC's return on Hopper can
    drop between evaluations, so the best one is kept)."""

    def __init__(self, args: ExpertArgs, run_dir: Path):
        super().__init__()
        self.args, self.run_dir = args, run_dir

    def _on_step(self) -> bool:
        card = {"steps": self.num_timesteps, "eval5_return_mean": self.parent.best_mean_reward}
        export(self.model, self.args, card, self.run_dir / "best_expert")
        return True


class ResumableCheckpoint(CheckpointCallback):
    """SB3's checkpoint (model, replay buffer, ``VecNormalize`` statistics) under ``run_dir/checkpoints``,
    then ``state.json`` (its step and the wall time so far, written last) and the previous checkpoint's
    files removed: only the latest is kept (an off-policy replay buffer is hundreds of MB)."""

    PREFIX = "model"

    def __init__(self, every: int, run_dir: Path, clock: WallClock):
        super().__init__(
            every, str(run_dir / "checkpoints"), self.PREFIX, save_replay_buffer=True, save_vecnormalize=True
        )
        self.run_dir, self.clock = run_dir, clock

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            super()._on_step()
            self._keep_only_the_latest()
        return True

    def save_now(self) -> None:
        """A checkpoint at the current step, whatever ``every`` is (the end of training)."""
        every, self.save_freq = self.save_freq, 1
        try:
            super()._on_step()
        finally:
            self.save_freq = every
        self._keep_only_the_latest()

    def _keep_only_the_latest(self) -> None:
        step = self.num_timesteps
        state = {"steps": step, "wall_time_s": self.clock(), "checkpoint": f"{self.PREFIX}_{step}_steps"}
        (self.run_dir / "state.json").write_text(json.dumps(state))
        for path in Path(self.save_path).iterdir():
            if not path.name.endswith(f"_{step}_steps{path.suffix}"):
                path.unlink()
        for name in LEGACY_CHECKPOINT.values():
            (self.run_dir / name).unlink(missing_ok=True)


# the checkpoint layout before ResumableCheckpoint: model, replay buffer and statistics in the run directory
LEGACY_CHECKPOINT = {
    "model": "checkpoint.zip",
    "buffer": "replay_buffer.pkl",
    "normalize": "vec_normalize.pkl",
}


def load_checkpoint(algo, run_dir: Path, env, normalize: bool):
    """The model (and env) of the run's last checkpoint, its step and the wall time spent up to it; None
    when there is none. Reads ResumableCheckpoint's layout and the one before it."""
    state_file = run_dir / "state.json"
    if not state_file.exists():
        return None
    state = json.loads(state_file.read_text())
    if "checkpoint" in state:
        stem = run_dir / "checkpoints" / state["checkpoint"]
        prefix, suffix = (
            f"{ResumableCheckpoint.PREFIX}_",
            stem.name.removeprefix(f"{ResumableCheckpoint.PREFIX}_"),
        )
        model_file = stem.with_suffix(".zip")
        buffer_file = stem.parent / f"{prefix}replay_buffer_{suffix}.pkl"
        normalize_file = stem.parent / f"{prefix}vecnormalize_{suffix}.pkl"
    else:
        model_file, buffer_file, normalize_file = (run_dir / name for name in LEGACY_CHECKPOINT.values())
    if not model_file.exists():
        return None
    if normalize:
        env = VecNormalize.load(str(normalize_file), env)
    model = algo.load(model_file, env=env)
    if hasattr(model, "replay_buffer"):  # off-policy: resuming with an empty buffer would restart learning
        if not buffer_file.exists():
            raise FileNotFoundError(
                f"{model_file} has no replay buffer beside it ({buffer_file}); an off-policy run resumed "
                "without it would learn from an empty buffer. Restore the file, or start a new run_dir."
            )
        model.load_replay_buffer(buffer_file)
    return model, state["steps"], state["wall_time_s"]


def export(model, args: ExpertArgs, card: dict, stem: Path) -> Expert:
    """Export the model's deterministic actor (with its observation normalisation) under ``stem``."""
    vec = model.get_env()
    normalizer = vec if isinstance(vec, VecNormalize) else None
    card = {"env": args.env, "env_kwargs": args.env_kwargs, "algo": args.algo, **card}
    return export_sb3_actor(model, gym.make(args.env, **args.env_kwargs), card, stem, normalizer)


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


def training_callbacks(args: ExpertArgs, run_dir: Path, model, clock: WallClock, checkpoint) -> CallbackList:
    """Progress, evaluation (learning curve, best actor) and checkpoints. The evaluation env is wrapped
    like the training env (``VecNormalize`` frozen, rewards unnormalised), as ``EvalCallback`` needs; its
    best-so-far return carries over a resume."""
    eval_env = DummyVecEnv([lambda: Monitor(gym.make(args.env, **args.env_kwargs))])
    eval_env.seed(10_000)
    if isinstance(model.get_env(), VecNormalize):
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
    progress = Progress(args)
    evaluation = EvalCallback(
        eval_env,
        callback_on_new_best=ExportBest(args, run_dir),
        callback_after_eval=LearningCurveRow(run_dir, clock, progress),
        n_eval_episodes=args.eval_episodes,
        eval_freq=args.eval_every,
        log_path=str(run_dir),
        deterministic=True,
        verbose=0,
    )
    best = run_dir / "best_expert.json"
    if best.exists():
        evaluation.best_mean_reward = json.loads(best.read_text())["eval5_return_mean"]
    log = run_dir / "evaluations.npz"
    if log.exists():  # EvalCallback rewrites the whole log at each evaluation: start from what it held
        earlier = np.load(log)
        kept = earlier["timesteps"] <= model.num_timesteps
        evaluation.evaluations_timesteps = earlier["timesteps"][kept].tolist()
        evaluation.evaluations_results = earlier["results"][kept].tolist()
        evaluation.evaluations_length = earlier["ep_lengths"][kept].tolist()
    return CallbackList([progress, evaluation, checkpoint])


def train(args: ExpertArgs) -> Path:
    torch.set_num_threads(args.torch_threads)
    run_dir = Path(args.run_dir or f"eval/runs/experts/{args.env}-{args.algo}-s{args.seed}")
    run_dir.mkdir(parents=True, exist_ok=True)
    algo = algorithm_class(args.algo)
    kwargs, normalize = resolve_preset(args)
    env = DummyVecEnv([lambda: gym.make(args.env, **args.env_kwargs)])
    env.seed(args.seed)
    resumed = load_checkpoint(algo, run_dir, env, normalize)
    if resumed is not None:
        model, step, wall_offset = resumed
        if args.algo != "ppo":
            model.action_noise = action_noise(args, model.get_env())
        # Drop learning-curve rows written after the checkpoint (they would be repeated).
        curve = run_dir / "learning_curve.csv"
        if curve.exists():
            rows = [r for r in csv.reader(open(curve)) if int(float(r[0])) <= step]
            with open(curve, "w", newline="") as f:
                csv.writer(f).writerows(rows)
        print(f"resuming {run_dir} from step {model.num_timesteps}")
    else:
        wall_offset = 0.0
        if args.algo != "ppo":  # off-policy
            kwargs.setdefault("learning_starts", args.learning_starts)
            kwargs.setdefault("buffer_size", args.total_steps)  # keep every transition, no bigger
            kwargs.setdefault("action_noise", action_noise(args, env))
        if normalize:
            env = VecNormalize(env, gamma=kwargs.get("gamma", 0.99))
        model = algo("MlpPolicy", env, seed=args.seed, verbose=0, **kwargs)
        (run_dir / "args.json").write_text(json.dumps(asdict(args), indent=2))
    clock = WallClock(wall_offset)
    checkpoint = ResumableCheckpoint(args.checkpoint_every, run_dir, clock)
    remaining = args.total_steps - model.num_timesteps
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=training_callbacks(args, run_dir, model, clock, checkpoint),
            reset_num_timesteps=False,
        )
        state = run_dir / "state.json"
        if not state.exists() or json.loads(state.read_text())["steps"] != model.num_timesteps:
            checkpoint.save_now()
    # Candidates: the final actor and the best-evaluated snapshot; the better one over
    # `final_eval_episodes` episodes that no evaluation during training saw is exported (and shipped).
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
        "wall_time_s": round(json.loads((run_dir / "state.json").read_text())["wall_time_s"], 1),
        "eval_episodes": args.final_eval_episodes,
        "eval_return_mean": round(mean, 1),
        "eval_return_std": round(std, 1),
        "selected_from": {
            name: {"steps": int(candidates[name].card["steps"]), "eval_return_mean": round(m, 1)}
            for name, (m, _) in scores.items()
        },
        # the run folder by name: the card is shipped, the path was the training machine's
        "hyperparameters": {**asdict(args), "run_dir": run_dir.name},
        "stable_baselines3": __import__("stable_baselines3").__version__,
        "environment": environment(threads=args.torch_threads),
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
