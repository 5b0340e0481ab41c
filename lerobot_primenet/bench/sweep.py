"""Sweeps of benchmark x method x seed: record data, train (fast path), evaluate, tabulate.

    python -m lerobot_primenet.bench.sweep configs/bench_small.json            # run what is missing, then tabulate
    python -m lerobot_primenet.bench.sweep configs/bench_small.json --print-commands   # one line per run
    python -m lerobot_primenet.bench.sweep configs/bench_small.json --run BENCH METHOD SEED  # one run
    python -m lerobot_primenet.bench.sweep configs/bench_small.json --out outputs/mine  # elsewhere
    python -m lerobot_primenet.bench.sweep configs/bench_small.json --table-only  # tabulate what is done

Every run is one independent command (``--run``), so a cluster scheduler (a SLURM array, Ray) can spread
a sweep over machines; locally ``--jobs`` runs at most that many at once (default: the core count). A
run writes ``config.json``, ``run.log``, its checkpoint and ``metrics.json`` under
``<out>/runs/<benchmark>/<method>/seed<k>/``; a run whose ``metrics.json`` exists is never redone, and
with ``checkpoint_every`` (or ``eval_points`` > 1) one stopped in the middle of training resumes from its
last checkpoint. With ``eval_points`` > 1 a run is evaluated at that many evenly spaced checkpoints
(``evaluations.json``) and scored on the mean of the last ``score_last``. Demonstration datasets are
recorded once per benchmark under ``<out>/datasets/``. The table (``table.md`` / ``results.json``, mean ±
std over seeds with ddof=1, and the benchmark's headroom), ``returns.png`` and ``curves.png`` are written
to ``<out>``.

Config file (JSON): ``{"out": ..., "seeds": [...], "steps": ..., "batch_size": ..., "eval_episodes": ...,
"eval_points"?, "score_last"?, "checkpoint_every"?, "benchmarks": [{"name", "task", "pomdp", "frames",
"epochs"?, "episode_length"?, "expert"?, "env_options"?, "policy_overrides"?, "method_overrides"?}],
"methods": [{"name", "policy_type", "overrides"?, "seeds"?}]}`` (the fields are documented on
:class:`Benchmark`, :class:`Method` and :class:`SweepConfig`). The same data, budget rule, seeds and
evaluation episodes for every method.
``"compare_with": {"results": "eval/results/bench_mujoco", "methods": ["vanilla_bc", "primenet"]}`` adds
those methods' rows from another sweep's ``results.json`` to the table (checked to share the benchmarks,
seeds, steps, batch size and episodes), so a sweep of stock policies is read beside the plugin's methods.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..common.provenance import current_commit, provenance
from .stats import seed_std

# driving demonstrations (and DAgger's rollouts) draw one traffic level per route
DEMONSTRATION_TRAFFIC = "mixed"


@dataclass
class Benchmark:
    name: str
    env: str = "mujoco_pomdp"  # or "urban_driving"
    task: str = "Hopper-v5"
    pomdp: str = "positions_only"
    frames: int = 20_000  # demonstration transitions (paper: Hopper 20k, HalfCheetah / Ant 10k)
    episode_length: int | None = None  # evaluation and recording time limit; None = the task's
    demonstrator: str = "shipped"  # "shipped" expert, or "random" (smoke runs only); driving: "rule"
    # name of the shipped expert (lerobot_primenet/experts/shipped/<name>.json); "" = the task's SAC
    # expert (named after the task)
    expert: str = ""
    # extra mujoco_pomdp env-config fields of the task, for recording and evaluation alike, e.g.
    # {"contact_forces": true} (Ant's 105-dim observation) or {"frame_skip": 1}
    env_options: dict = field(default_factory=dict)
    # training length in epochs over the demonstrations: steps = epochs * ceil(frames / batch_size)
    # (the paper: 1000); None = the sweep's `steps`
    epochs: int | None = None
    dart_noise_std: float = 0.0
    dart_noise_fraction: float = 1.0  # share of noisy steps (driving: 0.1, in bursts)
    # --policy.<key>=<value> flags given to EVERY method on this benchmark (driving: the 7-frame history)
    policy_overrides: dict = field(default_factory=dict)
    # {method name: {key: value}}: flags for one method on this benchmark only, after the two above (a
    # baseline's authors' setting for this task, e.g. FCA's adversary weight on Hopper)
    method_overrides: dict = field(default_factory=dict)
    traffic_levels: list[str] = field(default_factory=lambda: ["empty", "regular", "dense"])  # driving eval

    @property
    def driving(self) -> bool:
        return self.env == "urban_driving"

    @property
    def expert_name(self) -> str:
        return self.expert or self.task

    def steps(self, sweep_steps: int, batch_size: int) -> int:
        """Gradient steps of every run on this benchmark."""
        return sweep_steps if self.epochs is None else self.epochs * -(-self.frames // batch_size)


@dataclass
class Method:
    name: str
    policy_type: str
    overrides: dict = field(default_factory=dict)  # extra --policy.<key>=<value> flags
    # Env keys the observation is recorded and evaluated under (mujoco_pomdp's observation_keys):
    # ["agent_pos"] = observation.state (the plugin's methods); stock ACT needs ["environment_state"],
    # Diffusion ["agent_pos", "environment_state"]. The same observations either way.
    observation_keys: list[str] = field(default_factory=lambda: ["agent_pos"])
    # Extra env-config fields the demonstrations are recorded with (a dataset of their own), e.g. on
    # driving {"image_channels": 3, "blank_state": true} for stock policies with torchvision backbones
    # that also require observation.state. Evaluation reads the same layout from the checkpoint.
    env_overrides: dict = field(default_factory=dict)
    # "fast_train" (offline BC on the demonstrations) or "dagger" (lerobot_primenet.dagger: online, with
    # expert queries; its training passes together take the sweep's `steps`); `dagger` holds DAggerArgs
    # fields such as {"rounds": 4, "query_budget": 8000}.
    trainer: str = "fast_train"
    dagger: dict = field(default_factory=dict)
    # seeds of this method; None = the sweep's (a key pair of methods can get more seeds than the rest)
    seeds: list[int] | None = None

    def __post_init__(self) -> None:
        if self.env_overrides and self.trainer == "dagger":
            # DAgger's learner rolls out in an env built from its own flags, not from these overrides
            raise ValueError(f"Method {self.name}: env_overrides are not supported with the dagger trainer.")


@dataclass
class Reference:
    """Rows of another sweep shown beside this one's: its results folder and which of its methods."""

    results: str
    methods: list[str]


@dataclass
class SweepConfig:
    benchmarks: list[Benchmark]
    methods: list[Method]
    out: str = "eval/results/bench"
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    steps: int = 20_000
    batch_size: int = 64
    eval_episodes: int = 50
    eval_batch_size: int = 10
    jobs: int = 0  # parallel runs; 0 = the number of cores
    # fast-path steps between resumable checkpoints (0: one at the end). A run stopped in the middle of
    # training (a session ending, a preempted cluster job) then resumes from its last checkpoint instead
    # of starting over, with the same result (the sampler's and LeRobot's RNG states are restored).
    # DAgger runs always start over.
    checkpoint_every: int = 0
    compare_with: Reference | None = None  # rows from another sweep with the same settings
    # evaluations during training, evenly spaced (20 = every 5%; 1 = the final checkpoint only), each
    # over `eval_episodes`; a run's score is the mean of the last `score_last` of them (the paper: "the
    # last three evaluation steps"). Fast-train checkpoints are then written at each evaluation point.
    eval_points: int = 1
    score_last: int = 1

    def __post_init__(self) -> None:
        methods = {m.name for m in self.methods}
        for bench in self.benchmarks:
            unknown = set(bench.method_overrides) - methods
            if unknown:
                raise ValueError(
                    f"Benchmark {bench.name}: method_overrides name unknown methods {sorted(unknown)}."
                )
        if not 1 <= self.score_last <= self.eval_points:
            raise ValueError(
                f"score_last must be between 1 and eval_points={self.eval_points}, got {self.score_last}."
            )

    @classmethod
    def load(cls, path: str | Path, out: str | Path | None = None) -> SweepConfig:
        """The config file's sweep; ``out`` (if given) replaces its results folder."""
        raw = json.loads(Path(path).read_text())
        if out is not None:
            raw["out"] = str(out)
        raw["benchmarks"] = [Benchmark(**b) for b in raw["benchmarks"]]
        raw["methods"] = [Method(**m) for m in raw["methods"]]
        if raw.get("compare_with") is not None:
            raw["compare_with"] = Reference(**raw["compare_with"])
        return cls(**raw)

    def benchmark(self, name: str) -> Benchmark:
        return next(b for b in self.benchmarks if b.name == name)

    def seeds_of(self, method: Method) -> list[int]:
        return self.seeds if method.seeds is None else method.seeds

    def method(self, name: str) -> Method:
        return next(m for m in self.methods if m.name == name)


def run_dir(cfg: SweepConfig, bench: str, method: str, seed: int) -> Path:
    return Path(cfg.out) / "runs" / bench / method / f"seed{seed}"


def dataset_name(bench: Benchmark, method: Method) -> str:
    """One dataset per observation layout: the default one (``agent_pos``, no env overrides) is named
    after the benchmark, others get the keys and overrides appended."""
    parts = [] if list(method.observation_keys) == ["agent_pos"] else ["+".join(method.observation_keys)]
    parts += [f"{k}={json.dumps(v)}" for k, v in sorted(method.env_overrides.items())]
    return "__".join([bench.name, *parts])


def dataset_root(cfg: SweepConfig, bench: Benchmark, method: Method) -> Path:
    return Path(cfg.out) / "datasets" / dataset_name(bench, method)


def prepare_dataset(cfg: SweepConfig, bench: Benchmark, method: Method) -> Path:
    """Record the benchmark's demonstrations once per observation layout (same seed, so the same
    episodes; written to a temporary folder, then moved). Runs started side by side (``--run`` commands
    of one sweep, a cluster array) take a file lock, so one records while the others wait for it."""
    root = dataset_root(cfg, bench, method)
    if root.exists():
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.with_name(root.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not root.exists():
            _record_benchmark(bench, method, root)
    return root


def _record_benchmark(bench: Benchmark, method: Method, root: Path) -> None:
    from ..datasets import expert_actor, record_dataset
    from ..tasks import get_task

    tmp = root.with_name(root.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    env_cfg = recording_env_config(bench, method)
    expert = "shipped" if bench.driving else f"shipped:{bench.expert_name}"
    actor = (
        None if bench.demonstrator == "random" else expert_actor(get_task(env_cfg).expert(env_cfg, expert))
    )
    record_dataset(
        env_cfg,
        actor,
        f"local/{dataset_name(bench, method)}",
        tmp,
        bench.frames,
        seed=0,
        actor_name=f"shipped:{bench.expert_name}" if bench.demonstrator == "shipped" else bench.demonstrator,
        action_noise_std=bench.dart_noise_std,
        action_noise_fraction=bench.dart_noise_fraction,
    )
    tmp.rename(root)


def recording_env_config(bench: Benchmark, method: Method):
    """The env config the benchmark's demonstrations are recorded in, in the method's observation layout."""
    if bench.driving:
        from ..envs import UrbanDrivingEnv

        return UrbanDrivingEnv(
            traffic=DEMONSTRATION_TRAFFIC, **_episode_length(bench), **method.env_overrides
        )
    return mujoco_env_config(bench, method, render_every=25)


def mujoco_env_config(bench: Benchmark, method: Method, render_every: int):
    """The benchmark's ``mujoco_pomdp`` env config in the method's observation layout."""
    from ..envs import MujocoPOMDPEnv

    return MujocoPOMDPEnv(
        task=bench.task,
        pomdp=bench.pomdp,
        episode_length=bench.episode_length,
        render_every=render_every,
        observation_keys=method.observation_keys,
        **bench.env_options,
        **method.env_overrides,
    )


def _episode_length(bench: Benchmark) -> dict:
    return {} if bench.episode_length is None else {"episode_length": bench.episode_length}


def run_command(
    cfg_path: str | Path, bench: str, method: str, seed: int, out: str | Path | None = None
) -> list[str]:
    command = [sys.executable, "-m", "lerobot_primenet.bench.sweep", str(cfg_path)]
    if out is not None:
        command += ["--out", str(out)]
    return [*command, "--run", bench, method, str(seed)]


def train_run(cfg: SweepConfig, bench: Benchmark, method: Method, seed: int, out: Path) -> tuple[Path, float]:
    """Train the run; returns the checkpoint and the wall time. A run folder whose training stopped after
    a resumable checkpoint (same run config) resumes from it; any other unfinished folder starts afresh.
    The wall time of a resumed run adds the time spent up to that checkpoint (work done after it and
    lost is not counted: it is redone)."""
    root = prepare_dataset(cfg, bench, method)
    overrides = {**bench.policy_overrides, **method.overrides, **bench.method_overrides.get(method.name, {})}
    run_config = {
        "benchmark": asdict(bench),
        "method": asdict(method),
        "seed": seed,
        "steps": bench.steps(cfg.steps, cfg.batch_size),
        "batch_size": cfg.batch_size,
        "eval_episodes": cfg.eval_episodes,
    }
    if cfg.eval_points > 1:  # keys absent otherwise, so runs made before they existed still resume
        run_config.update(eval_points=cfg.eval_points, score_last=cfg.score_last)
    run_config = json.dumps(run_config, indent=2)
    resume_from, earlier_s = None, 0.0
    if method.trainer == "dagger":
        train, checkpoint = dagger_command(cfg, bench, method, seed, root, overrides, out)
    elif method.trainer == "fast_train":
        train, checkpoint = fast_train_command(cfg, bench, method, seed, root, overrides, out)
        resume_from, earlier_s = resumable_checkpoint(out, run_config)
    else:
        raise ValueError(
            f"Unknown trainer {method.trainer!r} for method {method.name}: fast_train or dagger."
        )
    if resume_from is None:
        shutil.rmtree(out, ignore_errors=True)  # a run that did not finish training: start it over
        out.mkdir(parents=True)
        (out / "config.json").write_text(run_config)
    else:
        train = resume_command(resume_from, out)
    start = time.perf_counter()
    with open(out / "run.log", "a" if resume_from else "w") as log:
        if resume_from is not None:
            log.write(f"\n--- resumed from {resume_from.name} (after {earlier_s:.0f} s) ---\n")
            log.flush()
        subprocess.run(
            train,
            check=True,
            stdout=log,
            stderr=subprocess.STDOUT,
            env={**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"},
        )
    if cfg.eval_points == 1:  # otherwise the evaluation points' checkpoints are kept until evaluated
        prune_checkpoints(out / "train/checkpoints")
    return checkpoint, earlier_s + time.perf_counter() - start


def resumable_checkpoint(out: Path, run_config: str) -> tuple[Path | None, float]:
    """The last checkpoint of an interrupted fast_train run in ``out`` (its step folder) and the wall time
    spent up to it, or (None, 0) when there is none or the folder was made for another run config (then
    it is started over)."""
    from ..fast_train import resumable_wall_s

    last = out / "train/checkpoints/last"
    config = out / "config.json"
    if not last.exists() or not config.exists() or config.read_text() != run_config:
        return None, 0.0
    wall_s = resumable_wall_s(last)
    return (None, 0.0) if wall_s is None else (last.resolve(), wall_s)


def resume_command(checkpoint: Path, out: Path) -> list[str]:
    """``fast_train --resume=true`` from ``checkpoint``, into the run's own train folder (where the run
    folder may have moved since: ``--output_dir`` overrides the path saved in the checkpoint)."""
    return [
        sys.executable,
        "-m",
        "lerobot_primenet.fast_train",
        f"--config_path={checkpoint / 'pretrained_model/train_config.json'}",
        "--resume=true",
        f"--output_dir={out / 'train'}",
    ]


def prune_checkpoints(checkpoints: Path) -> None:
    """Keep only the checkpoint ``last`` points to: the others only served to resume (each of a stock
    policy's is ~140 MB with its optimizer state)."""
    if not (checkpoints / "last").exists():
        return
    keep = (checkpoints / "last").resolve()
    for step_dir in checkpoints.iterdir():
        if step_dir.is_dir() and not step_dir.is_symlink() and step_dir.resolve() != keep:
            shutil.rmtree(step_dir)


def evaluation_steps(cfg: SweepConfig, bench: Benchmark) -> list[int]:
    """Training steps at which a fast-train run is evaluated: ``eval_points`` evenly spaced, the last at
    the end of training."""
    steps = bench.steps(cfg.steps, cfg.batch_size)
    if steps % cfg.eval_points:
        raise ValueError(
            f"{bench.name}: {steps} steps do not split into eval_points={cfg.eval_points} equal parts."
        )
    return [steps * k // cfg.eval_points for k in range(1, cfg.eval_points + 1)]


def run_score(evaluations: list[dict], score_last: int) -> float:
    """A run's score: the mean return of its last ``score_last`` evaluations (in step order)."""
    if len(evaluations) < score_last:
        raise ValueError(f"{len(evaluations)} evaluations, fewer than score_last={score_last}.")
    ordered = sorted(evaluations, key=lambda e: e["step"])
    return float(np.mean([e["avg_return"] for e in ordered[-score_last:]]))


def run_one(cfg: SweepConfig, bench_name: str, method_name: str, seed: int) -> dict:
    """Train one method on one benchmark with one seed (fast path), evaluate it, write metrics.json.

    A run whose training finished (``trained.json``) but whose evaluation did not is only evaluated;
    with ``eval_points`` > 1 each evaluated checkpoint is recorded in ``evaluations.json`` (and then
    deleted, unless it is the last), so an interrupted evaluation resumes where it stopped."""
    from .evaluate import evaluate_checkpoint, evaluate_suites

    bench, method = cfg.benchmark(bench_name), cfg.method(method_name)
    out = run_dir(cfg, bench_name, method_name, seed)
    if (out / "metrics.json").exists():
        return json.loads((out / "metrics.json").read_text())
    trained = out / "trained.json"
    if trained.exists():
        done = json.loads(trained.read_text())
        checkpoint, train_s = Path(done["checkpoint"]), done["train_s"]
    else:
        commit = current_commit()
        checkpoint, train_s = train_run(cfg, bench, method, seed, out)
        done = {"checkpoint": str(checkpoint), "train_s": train_s, "commit": commit}
        trained.write_text(json.dumps(done, indent=2))
    provenance_fields = {"commit": done["commit"]} if "commit" in done else {}
    eval_seed = 100_000 + 1000 * seed
    if bench.driving:
        from ..envs import UrbanDrivingEnv

        levels = evaluate_suites(  # the observation layout is read from the checkpoint
            checkpoint,
            UrbanDrivingEnv(**_episode_length(bench)),
            cfg.eval_episodes,
            cfg.eval_batch_size,
            eval_seed,
            bench.traffic_levels,
        )
        metrics = {
            "benchmark": bench_name,
            "method": method_name,
            "seed": seed,
            "train_s": train_s,
            **provenance_fields,
            "avg_return": float(np.mean([m["avg_return"] for m in levels.values()])),
            "pc_success": float(np.mean([m["pc_success"] for m in levels.values()])),
            "levels": levels,
        }
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
        return metrics
    env_cfg = mujoco_env_config(bench, method, render_every=0)
    if cfg.eval_points == 1 or method.trainer == "fast_train":
        episodes = cfg.eval_episodes
        points = (
            [(bench.steps(cfg.steps, cfg.batch_size), checkpoint)]
            if cfg.eval_points == 1
            else [(step, step_checkpoint(out, cfg, bench, step)) for step in evaluation_steps(cfg, bench)]
        )
    else:  # DAgger keeps only its final checkpoint: it gets the episodes of the last `score_last` points
        episodes = cfg.eval_episodes * cfg.score_last
        points = [(bench.steps(cfg.steps, cfg.batch_size), checkpoint)]
    log_path = out / "evaluations.json"
    evaluations = json.loads(log_path.read_text()) if log_path.exists() else []
    for step, path in tqdm(points, desc=f"evaluating {bench_name}/{method_name}/seed{seed}", unit="ckpt"):
        if any(e["step"] == step for e in evaluations):
            continue
        evaluation = evaluate_checkpoint(path, env_cfg, episodes, cfg.eval_batch_size, seed=eval_seed)
        evaluations.append({"step": step, **evaluation})
        log_path.write_text(json.dumps(evaluations, indent=2))
        if step != points[-1][0]:
            shutil.rmtree(path.parent)  # the step folder; only the last checkpoint is kept
    last = max(evaluations, key=lambda e: e["step"])
    score_last = min(cfg.score_last, len(evaluations))
    metrics = {
        "benchmark": bench_name,
        "method": method_name,
        "seed": seed,
        "train_s": train_s,
        **provenance_fields,
        **last,
        "avg_return": run_score(evaluations, score_last),
        "final_return": last["avg_return"],
        "score_last": score_last,
        "eval_s": float(sum(e["eval_s"] for e in evaluations)),
        "curve": [
            {"step": e["step"], "avg_return": e["avg_return"], "pc_success": e["pc_success"]}
            for e in sorted(evaluations, key=lambda e: e["step"])
        ],
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics


def step_checkpoint(out: Path, cfg: SweepConfig, bench: Benchmark, step: int) -> Path:
    """The pretrained_model folder of a fast-train run's checkpoint at ``step``."""
    from lerobot.common.train_utils import get_step_checkpoint_dir

    total = bench.steps(cfg.steps, cfg.batch_size)
    return get_step_checkpoint_dir(out / "train", total, step) / "pretrained_model"


def _policy_flags(overrides: dict, prefix: str = "--policy.") -> list[str]:
    return [f"{prefix}{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in overrides.items()]


def fast_train_command(cfg, bench, method, seed, root, overrides, out) -> tuple[list[str], Path]:
    """``lerobot_primenet.fast_train`` (lerobot-train's flags) and where its checkpoint lands. Checkpoints
    are written at every evaluation point (``eval_points`` > 1) or every ``checkpoint_every`` steps."""
    steps = bench.steps(cfg.steps, cfg.batch_size)
    if cfg.eval_points > 1:
        save_freq = evaluation_steps(cfg, bench)[0]
    else:
        save_freq = cfg.checkpoint_every or steps
    command = [
        sys.executable,
        "-m",
        "lerobot_primenet.fast_train",
        f"--policy.type={method.policy_type}",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        f"--dataset.repo_id=local/{dataset_name(bench, method)}",
        f"--dataset.root={root}",
        "--dataset.use_imagenet_stats=false",
        f"--steps={steps}",
        f"--batch_size={cfg.batch_size}",
        f"--save_freq={save_freq}",
        f"--log_freq={max(1, steps // 100)}",
        f"--seed={seed}",
        "--wandb.enable=false",
        f"--output_dir={out / 'train'}",
        *_policy_flags(overrides),
    ]
    return command, out / "train/checkpoints/last/pretrained_model"


def dagger_command(cfg, bench, method, seed, root, overrides, out) -> tuple[list[str], Path]:
    """``lerobot_primenet.dagger`` on the benchmark's demonstrations: rounds + 1 training passes that
    together take the sweep's ``steps``, so DAgger gets the same gradient budget as every offline method."""
    rounds = int(method.dagger.get("rounds", 4))
    # the learner's rollouts: the env the demonstrations were recorded in
    env_flags = (
        [f"--env={bench.env}", f"--traffic={DEMONSTRATION_TRAFFIC}"]
        if bench.driving
        else [
            f"--task={bench.task}",
            f"--pomdp={bench.pomdp}",
            f"--env-options={json.dumps(bench.env_options)}",
            f"--expert=shipped:{bench.expert_name}",
        ]
    )
    command = [
        sys.executable,
        "-m",
        "lerobot_primenet.dagger",
        f"--dataset-root={root}",
        f"--repo-id=local/{dataset_name(bench, method)}",
        f"--output-dir={out / 'train'}",
        *env_flags,
        f"--policy-type={method.policy_type}",
        f"--policy-overrides={json.dumps(overrides)}",
        f"--rounds={rounds}",
        f"--query-budget={int(method.dagger.get('query_budget', 8000))}",
        *(
            [f"--epochs-per-pass={bench.epochs // (rounds + 1)}"]
            if bench.epochs is not None
            else [f"--steps-per-round={cfg.steps // (rounds + 1)}"]
        ),
        f"--batch-size={cfg.batch_size}",
        f"--seed={seed}",
        *([f"--episode-length={bench.episode_length}"] if bench.episode_length else []),
    ]
    return command, out / "train/pretrained_model"


def expert_return(name: str) -> float | None:
    """The return on the card of the shipped expert ``name``, None if there is no such expert."""
    from ..experts.expert import list_shipped

    shipped = list_shipped()
    if name not in shipped:
        return None
    return json.loads(shipped[name].with_suffix(".json").read_text()).get("eval_return_mean")


def aggregate(cfg: SweepConfig, cfg_path: str | Path | None = None) -> dict:
    """Mean ± std over seeds per benchmark and method; writes table.md, results.json, returns.png."""
    table: dict = {}
    for bench in cfg.benchmarks:
        reference = expert_return(bench.expert_name) if bench.demonstrator == "shipped" else None
        for method in cfg.methods:
            runs = [run_dir(cfg, bench.name, method.name, s) / "metrics.json" for s in cfg.seeds_of(method)]
            metrics = [json.loads(p.read_text()) for p in runs if p.exists()]
            if not metrics:
                continue
            if bench.driving:
                table.setdefault(bench.name, {})[method.name] = driving_entry(bench, metrics)
                continue
            returns = np.array([m["avg_return"] for m in metrics])
            std = seed_std(returns)
            entry = {
                "seeds": len(metrics),
                "seed_values": [m.get("seed") for m in metrics],
                **_commits(metrics),
                "returns": returns.tolist(),
                "return_mean": float(returns.mean()),
                "return_std": std,
                "success_mean": float(np.mean([m["pc_success"] for m in metrics])),
                "train_s_mean": float(np.mean([m["train_s"] for m in metrics])),
            }
            if reference:
                entry["expert_return"] = reference
                entry["normalized_mean"] = float(returns.mean() / reference)
                entry["normalized_std"] = None if std is None else std / reference
            if any("curve" in m for m in metrics):
                entry["curves"] = {str(m.get("seed")): m["curve"] for m in metrics if "curve" in m}
            table.setdefault(bench.name, {})[method.name] = entry
    for bench_name, rows in reference_rows(cfg).items():
        if bench_name in table:  # beside this sweep's own runs only; "Not run yet" stays true
            table[bench_name].update(rows)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = provenance(f"python -m lerobot_primenet.bench.sweep {cfg_path}", [])
    (out / "results.json").write_text(json.dumps({**meta, "config": asdict(cfg), "results": table}, indent=2))
    (out / "table.md").write_text(
        render_table(cfg, table) + f"\n`{meta['command']}` at commit {meta['commit']}, {meta['date']}\n"
    )
    plot(
        table,
        out / "returns.png",
        {b.name: "success % (mean over traffic levels)" for b in cfg.benchmarks if b.driving},
    )
    if any("curves" in e for rows in table.values() for e in rows.values()):
        plot_curves(table, out / "curves.png")
    return table


def _commits(metrics: list[dict]) -> dict:
    commits = sorted({m["commit"] for m in metrics if "commit" in m})
    return {"commits": commits} if commits else {}


SHARED_SETTINGS = ("seeds", "steps", "batch_size", "eval_episodes")


def reference_rows(cfg: SweepConfig) -> dict:
    """``{benchmark: {"<method> (<their folder>)": entry}}`` from ``cfg.compare_with``'s results.json.

    Refuses a sweep whose seeds, steps, batch size, episodes or benchmark definitions differ: its rows
    would not be comparable with this sweep's."""
    ref = cfg.compare_with
    if ref is None:
        return {}
    path = Path(ref.results) / "results.json"
    if not path.exists():
        raise FileNotFoundError(f"compare_with: {path} does not exist; tabulate that sweep first.")
    theirs = json.loads(path.read_text())
    their_cfg = theirs["config"]
    for key in SHARED_SETTINGS:
        if their_cfg[key] != getattr(cfg, key):
            raise ValueError(
                f"compare_with {ref.results}: its {key} is {their_cfg[key]}, this sweep's is "
                f"{getattr(cfg, key)}; its rows would not be comparable."
            )
    unknown = set(ref.methods) - {m["name"] for m in their_cfg["methods"]}
    if unknown:
        raise ValueError(f"compare_with {ref.results}: it has no method(s) {sorted(unknown)}.")
    their_benches = {b["name"]: b for b in their_cfg["benchmarks"]}
    label = Path(ref.results).name
    rows: dict = {}
    for bench in cfg.benchmarks:
        if bench.name not in their_benches:
            continue
        ours, other = asdict(bench), their_benches[bench.name]
        differ = sorted(k for k in ours.keys() & other.keys() if ours[k] != other[k])
        if differ:
            raise ValueError(f"compare_with {ref.results}: benchmark {bench.name} differs in {differ}.")
        for method in ref.methods:
            entry = theirs["results"].get(bench.name, {}).get(method)
            if entry is not None:
                rows.setdefault(bench.name, {})[f"{method} ({label})"] = entry
    return rows


def _row_names(cfg: SweepConfig, entries: list[dict]) -> list[str]:
    """The sweep's own methods, then any rows taken from its ``compare_with`` sweep."""
    own = [m.name for m in cfg.methods]
    return own + list(dict.fromkeys(n for e in entries for n in e if n not in own))


DRIVING_METRICS = (
    "pc_success",
    "pc_timeout",
    "pc_collision",
    "pc_off_road",
    "progress",
    "red_lights_per_route",
)
DRIVING_HEADERS = ("success %", "timeout %", "collision %", "off-road %", "progress %", "red lights / route")


def level_metric(level: dict, key: str) -> float:
    """One NoCrash metric of one traffic level's evaluation. Red lights run per route is derived from the
    level's total, so results written before that column existed tabulate the same way: success alone does
    not count them (as in NoCrash), and on this corridor a car that ignores every light can still finish."""
    if key == "red_lights_per_route":
        return level["red_light_violations"] / level["n_episodes"]
    return level[key]


def driving_entry(bench: Benchmark, metrics: list[dict]) -> dict:
    """Per traffic level: mean ± std over seeds of each NoCrash metric."""
    entry = {
        "seeds": len(metrics),
        "seed_values": [m.get("seed") for m in metrics],
        **_commits(metrics),
        "train_s_mean": float(np.mean([m["train_s"] for m in metrics])),
    }
    for level in bench.traffic_levels:
        for key in DRIVING_METRICS:
            values = np.array([level_metric(m["levels"][level], key) for m in metrics])
            entry[f"{level}/{key}"] = {
                "mean": float(values.mean()),
                "std": seed_std(values),
                "values": values.tolist(),
            }
    # the plot's single number: success averaged over levels
    success = np.array(
        [[level_metric(m["levels"][lv], "pc_success") for lv in bench.traffic_levels] for m in metrics]
    )
    entry["returns"] = success.mean(axis=1).tolist()
    entry["return_mean"] = float(success.mean())
    entry["return_std"] = seed_std(success.mean(axis=1))
    return entry


def mean_pm_std(mean: float, std: float | None, digits: int = 0) -> str:
    """``mean ± std``; a single seed shows the mean alone."""
    return f"{mean:.{digits}f}" if std is None else f"{mean:.{digits}f} ± {std:.{digits}f}"


def _driving_cell(stat: dict | None, key: str) -> str:
    if stat is None:
        return "–"
    return f"{stat['mean']:.2f}" if key == "red_lights_per_route" else f"{stat['mean']:.0f}"


def render_driving_table(cfg: SweepConfig, bench: Benchmark, results: dict) -> str:
    """CARLA NoCrash's layout: % success, % timeout, % collision (+ % off-road), % route progress and red
    lights run per route, per traffic level. An entry from an older results.json without a metric shows
    "–" there."""
    head = " | ".join(f"{lv} " + " | ".join(DRIVING_HEADERS) for lv in bench.traffic_levels)
    lines = [
        f"{bench.name}: mean ± std (ddof=1) over seeds {cfg.seeds}, {cfg.eval_episodes} routes per traffic level "
        f"({cfg.steps} steps, batch {cfg.batch_size})",
        "",
        f"| method | {head} | train s |",
        "|---|" + "---|" * len(DRIVING_METRICS) * len(bench.traffic_levels) + "---|",
    ]
    for name in _row_names(cfg, [results]):
        e = results.get(name)
        if e is None:
            continue
        cells = []
        for lv in bench.traffic_levels:
            success = e[f"{lv}/pc_success"]
            cells.append(
                f"{mean_pm_std(success['mean'], success['std'])} | "
                + " | ".join(_driving_cell(e.get(f"{lv}/{k}"), k) for k in DRIVING_METRICS[1:])
            )
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {e['train_s_mean']:.0f} |")
    return "\n".join(lines) + "\n"


def render_table(cfg: SweepConfig, table: dict) -> str:
    driving = [
        render_driving_table(cfg, b, table[b.name]) for b in cfg.benchmarks if b.driving and b.name in table
    ]
    benches = [b for b in cfg.benchmarks if b.name in table and not b.driving]
    demonstrators = {b.name: b.demonstrator for b in cfg.benchmarks if b.name in table}
    footer = [*_incomplete_note(cfg, table), f"Demonstrators: {demonstrators}.", *_commits_note(table)]
    if not benches:
        return "\n".join([*driving, *footer]) + "\n"
    budget = (
        f"{cfg.steps} steps"
        if all(b.epochs is None for b in benches)
        else "; ".join(
            f"{b.name} {b.epochs} epochs = {b.steps(cfg.steps, cfg.batch_size)} steps" for b in benches
        )
    )
    score = (
        f"score = mean of the last {cfg.score_last} of {cfg.eval_points} evaluations during training"
        if cfg.eval_points > 1
        else "score = the final checkpoint's"
    )
    if cfg.eval_points > 1 and any(m.trainer != "fast_train" for m in cfg.methods):
        score += f" (DAgger: its final checkpoint over {cfg.score_last * cfg.eval_episodes} episodes)"
    lines = [
        f"Returns, mean ± std (ddof=1) over seeds {cfg.seeds}{_extra_seeds(cfg)} ({cfg.eval_episodes} eval episodes per "
        f"evaluation, {score}; {budget}, batch {cfg.batch_size}; normalised by the expert's return; "
        "train s = wall time of the training command per run)",
    ]
    for start in range(0, len(benches), BENCHMARKS_PER_TABLE):
        lines += ["", *_returns_table(cfg, table, benches[start : start + BENCHMARKS_PER_TABLE])]
    lines += ["", *_headroom_table(cfg, table, benches)]
    return "\n".join([*lines, "", *driving, "", *footer]) + "\n"


HEADROOM_ROWS = ("vanilla_bc", "dagger")


def _headroom_table(cfg: SweepConfig, table: dict, benches: list[Benchmark]) -> list[str]:
    """How much room a benchmark leaves for the copycat problem: the demonstrator's return and vanilla
    BC's share of it and of DAgger's (the paper's BC reaches 26-35% of DAgger on Hopper / HalfCheetah)."""
    lines = [
        "| benchmark | demonstrator | its return | BC / expert | BC / DAgger |",
        "|---|---|---|---|---|",
    ]
    for bench in benches:
        rows = table[bench.name]
        bc, dagger = (rows.get(name) for name in HEADROOM_ROWS)
        expert = expert_return(bench.expert_name) if bench.demonstrator == "shipped" else None
        ratio_expert = f"{bc['return_mean'] / expert:.2f}" if bc and expert else "–"
        ratio_dagger = f"{bc['return_mean'] / dagger['return_mean']:.2f}" if bc and dagger else "–"
        name = bench.expert_name if bench.demonstrator == "shipped" else bench.demonstrator
        shown = f"{expert:.0f}" if expert else "–"
        lines.append(f"| {bench.name} | {name} | {shown} | {ratio_expert} | {ratio_dagger} |")
    return lines


def _extra_seeds(cfg: SweepConfig) -> str:
    extra = [f"{m.name} {m.seeds}" for m in cfg.methods if m.seeds is not None and m.seeds != cfg.seeds]
    return f" ({'; '.join(extra)})" if extra else ""


def _commits_note(table: dict) -> list[str]:
    """The commits this table's runs were trained at (runs made before commits were recorded have none)."""
    commits = sorted({c for rows in table.values() for e in rows.values() for c in e.get("commits", [])})
    return [f"Runs trained at commit(s): {', '.join(commits)}."] if commits else []


def _incomplete_note(cfg: SweepConfig, table: dict) -> list[str]:
    """Say which benchmarks and methods have no finished run and which entries average fewer seeds than
    the sweep names (a sweep still running, or failed runs), so a partial table cannot pass for a full one."""
    own = {m.name: len(cfg.seeds_of(m)) for m in cfg.methods}
    partial = sorted(
        f"{m} on {b} ({e['seeds']} of {own.get(m, len(cfg.seeds))} seeds)"
        for b, methods in table.items()
        for m, e in methods.items()
        if e["seeds"] < own.get(m, len(cfg.seeds))
    )
    missing = [b.name for b in cfg.benchmarks if b.name not in table]
    notes = [f"Not run yet: {', '.join(missing)}."] if missing else []
    for bench in (b for b in cfg.benchmarks if b.name in table):
        absent = [m.name for m in cfg.methods if m.name not in table[bench.name]]
        if absent:
            notes.append(f"Not run yet on {bench.name}: {', '.join(absent)}.")
    if partial:
        notes.append("Incomplete (mean over the finished seeds only): " + "; ".join(partial) + ".")
    return [*notes, ""] if notes else []


BENCHMARKS_PER_TABLE = 2  # wider tables do not read in a README


def _returns_table(cfg: SweepConfig, table: dict, benches: list[Benchmark]) -> list[str]:
    """One Markdown table: a row per method, return / normalised return / train s per benchmark."""
    lines = [
        "| method | " + " | ".join(f"{b.name} return | norm. | train s" for b in benches) + " |",
        "|---|" + "---|---|---|" * len(benches),
    ]
    for name in _row_names(cfg, [table[b.name] for b in benches]):
        cells = []
        for bench in benches:
            e = table[bench.name].get(name)
            if e is None:
                cells.append("– | – | –")
                continue
            norm = (
                mean_pm_std(e["normalized_mean"], e["normalized_std"], 2) if "normalized_mean" in e else "–"
            )
            cells.append(
                f"{mean_pm_std(e['return_mean'], e['return_std'])} | {norm} | {e['train_s_mean']:.0f}"
            )
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def plot(table: dict, path: Path, ylabels: dict | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not table:
        return
    fig, axes = plt.subplots(1, len(table), figsize=(4.5 * len(table), 3.5), squeeze=False)
    for ax, (bench, methods) in zip(axes[0], table.items(), strict=True):
        names = list(methods)
        ax.bar(
            names,
            [methods[n]["return_mean"] for n in names],
            yerr=[methods[n]["return_std"] or 0.0 for n in names],
            capsize=3,
            color="tab:blue",
        )
        ax.set_title(bench)
        ax.set_ylabel((ylabels or {}).get(bench, "return"))
        ax.tick_params(axis="x", rotation=60)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_curves(table: dict, path: Path) -> None:
    """Learning curves: per benchmark, each method's mean return over seeds at every evaluation step
    (line), each seed's (dots), and the demonstrator's return (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    benches = {b: rows for b, rows in table.items() if any("curves" in e for e in rows.values())}
    fig, axes = plt.subplots(1, len(benches), figsize=(5 * len(benches), 3.8), squeeze=False)
    for ax, (bench, rows) in zip(axes[0], benches.items(), strict=True):
        for index, (name, entry) in enumerate((n, e) for n, e in rows.items() if "curves" in e):
            color = f"C{index % 10}"
            curves = list(entry["curves"].values())
            steps = [p["step"] for p in curves[0]]
            for curve in curves:
                ax.scatter(
                    [p["step"] for p in curve], [p["avg_return"] for p in curve], s=6, color=color, alpha=0.4
                )
            complete = [c for c in curves if [p["step"] for p in c] == steps]
            mean = np.mean([[p["avg_return"] for p in c] for c in complete], axis=0)
            ax.plot(steps, mean, color=color, label=name)
        expert = next((e["expert_return"] for e in rows.values() if "expert_return" in e), None)
        if expert:
            ax.axhline(expert, color="black", linestyle="--", linewidth=1, label="demonstrator")
        ax.set_title(bench)
        ax.set_xlabel("gradient steps")
        ax.set_ylabel("return")
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def sweep(cfg_path: str | Path, jobs: int | None = None, out: str | Path | None = None) -> dict:
    cfg = SweepConfig.load(cfg_path, out)
    for bench in cfg.benchmarks:
        for method in {dataset_name(bench, m): m for m in cfg.methods}.values():
            prepare_dataset(cfg, bench, method)
    todo = [
        (b.name, m.name, s)
        for b in cfg.benchmarks
        for m in cfg.methods
        for s in cfg.seeds_of(m)
        if not (run_dir(cfg, b.name, m.name, s) / "metrics.json").exists()
    ]
    workers = jobs or cfg.jobs or os.cpu_count() or 1
    failed = []
    with tqdm(total=len(todo), desc=f"sweep ({workers} parallel)", unit="run") as progress:

        def launch(run):
            result = subprocess.run(run_command(cfg_path, *run, out=out), capture_output=True, text=True)
            if result.returncode != 0:  # keep going; report every failure at the end
                failed.append(
                    f"{'/'.join(map(str, run))}: see {run_dir(cfg, *run) / 'run.log'}\n{result.stderr[-1500:]}"
                )
            progress.update()

        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(launch, todo))
    table = aggregate(cfg, cfg_path)
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(todo)} runs failed:\n" + "\n".join(failed))
    return table


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("config")
    parser.add_argument("--run", nargs=3, metavar=("BENCHMARK", "METHOD", "SEED"), help="run a single run")
    parser.add_argument("--print-commands", action="store_true", help="print one command per missing run")
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--out", default=None, help="results folder (default: the config's `out`)")
    parser.add_argument(
        "--table-only", action="store_true", help="tabulate the finished runs, run nothing (no data either)"
    )
    args = parser.parse_args(argv)
    cfg = SweepConfig.load(args.config, args.out)
    if args.table_only:
        aggregate(cfg, args.config)
        print((Path(cfg.out) / "table.md").read_text())
    elif args.run:
        import torch

        # One run = one core, like its training subprocess (OMP_NUM_THREADS=1): runs fill the cores side by
        # side, and runs whose evaluations each use torch's default thread pool spin against each other.
        torch.set_num_threads(1)
        bench, method, seed = args.run
        print(json.dumps(run_one(cfg, bench, method, int(seed))))
    elif args.print_commands:
        for b in cfg.benchmarks:
            for m in cfg.methods:
                for s in cfg.seeds_of(m):
                    if not (run_dir(cfg, b.name, m.name, s) / "metrics.json").exists():
                        print(" ".join(run_command(args.config, b.name, m.name, s, args.out)))
    else:
        sweep(args.config, args.jobs, args.out)
        print((Path(cfg.out) / "table.md").read_text())


if __name__ == "__main__":
    main()
