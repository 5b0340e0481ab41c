"""One run of a sweep: record the benchmark's demonstrations (once), train one method with one seed,
evaluate it (at the evaluation points), write ``metrics.json``. Every step resumes after an interruption."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import draccus
import numpy as np
from filelock import FileLock
from tqdm import tqdm

from ..common.provenance import current_commit, environment, load_average
from .budget import CALIBRATION_STEPS, reference_train_s, seconds_per_step, steps_for_seconds
from .config import (
    TRAINED_FILE,
    VALIDATION_SEED,
    Benchmark,
    Method,
    SweepConfig,
    dataset_name,
    dataset_root,
    evaluation_seed,
    run_dir,
    trained_checkpoint,
)

# EnvConfig fields whose values the config's __post_init__ derives from (or checks against) the others
DERIVED_ENV_FIELDS = ("features", "features_map", "fps")


def prepare_dataset(cfg: SweepConfig, bench: Benchmark, method: Method, split: str = "train") -> Path:
    """Record the benchmark's demonstrations once per observation layout (same seed, so the same
    episodes; written to a temporary folder, then moved). Runs started side by side (``--run`` commands
    of one sweep, a cluster array) take a file lock, so one records while the others wait for it.
    ``split="validation"``: the held-out demonstrations of a "converged" budget (another seed)."""
    root = dataset_root(cfg, bench, method, split)
    if root.exists():
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(root.with_name(root.name + ".lock")):
        if not root.exists():
            if split == "train":
                _record_benchmark(bench, method, root, bench.frames, seed=0)
            else:
                frames = method.validation_frames(bench.frames)
                _record_benchmark(bench, method, root, frames, seed=VALIDATION_SEED)
    return root


def _record_benchmark(bench: Benchmark, method: Method, root: Path, frames: int, seed: int) -> None:
    from ..datasets import expert_actor, record_dataset
    from ..tasks import get_task

    tmp = root.with_name(root.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    env_cfg = bench.recording_env_config(method)
    actor = (
        None
        if bench.demonstrator == "random"
        else expert_actor(get_task(env_cfg).expert(env_cfg, bench.expert_choice))
    )
    record_dataset(
        env_cfg,
        actor,
        f"local/{dataset_name(bench, method)}",
        tmp,
        frames,
        seed=seed,
        actor_name=f"shipped:{bench.expert_name}" if bench.demonstrator == "shipped" else bench.demonstrator,
        action_noise_std=bench.dart_noise_std,
        action_noise_fraction=bench.dart_noise_fraction,
    )
    tmp.rename(root)


# What every process of a run gets: one torch thread (a run is one core), no Hub, and no Flax in
# diffusers (LeRobot's policy factory imports diffusers, which imports JAX and Flax wherever they are
# installed, e.g. beside sbx; no benchmark uses them, and they cost seconds of every start-up).
RUN_ENVIRONMENT = {"OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1", "USE_FLAX": "0"}


def run_environment() -> dict[str, str]:
    """This process's environment with :data:`RUN_ENVIRONMENT` on top, for a run's subprocesses."""
    return {**os.environ, **RUN_ENVIRONMENT}


def run_command(
    cfg_path: str | Path, bench: str, method: str, seed: int, out: str | Path | None = None
) -> list[str]:
    """The command of one run; the run's benchmark, method and seed are its last three flags."""
    command = [sys.executable, "-m", "lerobot_primenet.bench.sweep", f"--config={cfg_path}"]
    if out is not None:
        command.append(f"--out={out}")
    return [*command, f"--benchmark={bench}", f"--method={method}", f"--seed={seed}"]


def train_run(cfg: SweepConfig, bench: Benchmark, method: Method, seed: int, out: Path) -> tuple[Path, float]:
    """Train the run; returns the checkpoint and the wall time. A run folder whose training stopped after
    a resumable checkpoint (same run config) resumes from it; any other unfinished folder starts afresh.
    The wall time of a resumed run adds the time spent up to that checkpoint (work done after it and
    lost is not counted: it is redone)."""
    root = prepare_dataset(cfg, bench, method)
    overrides = {**bench.policy_overrides, **method.overrides, **bench.method_overrides.get(method.name, {})}
    steps, budget = planned_steps(cfg, bench, method, seed, out, root, overrides)
    run_config = {
        "benchmark": asdict(bench),
        "method": asdict(method),
        "seed": seed,
        "steps": steps,
        "batch_size": cfg.batch_size,
        "eval_episodes": cfg.eval_episodes,
    }
    if cfg.eval_points > 1:  # keys absent otherwise, so runs made before they existed still resume
        run_config.update(eval_points=cfg.eval_points, score_last=cfg.score_last)
    if budget is not None:
        run_config["budget"] = budget
    run_config = json.dumps(run_config, indent=2)
    resume_from, earlier_s = None, 0.0
    if method.trainer == "dagger":
        train, checkpoint = dagger_command(cfg, bench, method, seed, root, overrides, out)
    elif method.trainer == "fast_train":
        flags = {}
        if method.budget == "converged":
            validation = prepare_dataset(cfg, bench, method, "validation")
            flags = {
                "validation_root": str(validation),
                "validation_repo_id": f"local/{validation.name}",
                **method.early_stopping_flags(),
            }
        train, checkpoint = fast_train_command(cfg, bench, method, seed, root, overrides, out, steps, flags)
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
            env=run_environment(),
        )
    return checkpoint, earlier_s + time.perf_counter() - start


def planned_steps(cfg, bench, method, seed, out, root, overrides) -> tuple[int, dict | None]:
    """The run's training steps (a "converged" run's cap) and, for an "equal_compute" budget, how they
    were set (kept in the run's config.json, so a resumed run does not time itself again)."""
    bench_steps = bench.steps(cfg.steps, cfg.batch_size)
    if method.budget == "steps":
        return bench_steps, None
    if method.budget == "converged":
        return method.max_steps(bench_steps), None
    saved = out / "config.json"
    if saved.exists():
        earlier = json.loads(saved.read_text())
        if earlier.get("method") == asdict(method) and "budget" in earlier:
            return earlier["steps"], earlier["budget"]
    folders = [Path(cfg.out), *([Path(cfg.compare_with.results)] if cfg.compare_with else [])]
    budget_s, seconds, folder = reference_train_s(folders, bench.name, method.compute_reference)
    timed = {**overrides, **method.calibration_overrides}
    rate = time_steps(cfg, bench, method, seed, root, timed, out.with_name(out.name + ".timing"))
    budget = {
        "reference": method.compute_reference,
        "reference_results": str(folder),
        "reference_train_s": seconds,
        "budget_s": budget_s,
        "calibration_steps": CALIBRATION_STEPS,
        "s_per_step": rate,
    }
    return steps_for_seconds(budget_s, rate, cfg.eval_points), budget


def time_steps(
    cfg, bench, method, seed, root, overrides, timing: Path, steps: int = CALIBRATION_STEPS
) -> float:
    """Seconds per training step of the method on the benchmark's data, from a ``steps``-step run in
    ``timing`` (deleted afterwards)."""
    from ..fast_train import read_log

    shutil.rmtree(timing, ignore_errors=True)
    untimed = replace(cfg, eval_points=1, score_last=1, checkpoint_every=0)
    command, _ = fast_train_command(untimed, bench, method, seed, root, overrides, timing, steps)
    command.append("--save_checkpoint=false")
    done = subprocess.run(
        command,
        capture_output=True,
        text=True,
        env=run_environment(),
    )
    if done.returncode != 0:
        shutil.rmtree(timing, ignore_errors=True)
        raise RuntimeError(
            f"The timing run of {method.name} on {bench.name} failed (exit {done.returncode}):\n"
            + "\n".join(done.stderr.strip().splitlines()[-15:])
        )
    rate = seconds_per_step(read_log(timing / "train/train_log.csv"))
    shutil.rmtree(timing)
    return rate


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


def evaluation_steps(steps: int, eval_points: int) -> list[int]:
    """Training steps at which a fast-train run of ``steps`` steps is evaluated: ``eval_points`` evenly
    spaced, the last at the end of training."""
    if steps % eval_points:
        raise ValueError(f"{steps} steps do not split into eval_points={eval_points} equal parts.")
    return [steps * k // eval_points for k in range(1, eval_points + 1)]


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
    deleted, unless it is the last), so an interrupted evaluation resumes where it stopped. Each
    evaluation covers the benchmark's suites (see :func:`~lerobot_primenet.bench.evaluate.evaluate_point`)."""
    from .evaluate import evaluate_point

    bench, method = cfg.benchmark(bench_name), cfg.method(method_name)
    out = run_dir(cfg, bench_name, method_name, seed)
    if (out / "metrics.json").exists():
        return json.loads((out / "metrics.json").read_text())
    trained = out / TRAINED_FILE
    if trained.exists():
        done = json.loads(trained.read_text())
        checkpoint, train_s = trained_checkpoint(out), done["train_s"]
    else:
        commit, load_at_start = current_commit(), load_average()
        checkpoint, train_s = train_run(cfg, bench, method, seed, out)
        done = {
            "checkpoint": checkpoint.relative_to(out).as_posix(),
            "train_s": train_s,
            "commit": commit,
            # the training subprocess runs with OMP_NUM_THREADS=1
            "environment": environment(threads=1),
            "load_average": {"start": load_at_start, "end": load_average()},
        }
        if method.budget != "steps":  # where training ended (a "converged" run: where it stopped)
            done["steps"] = trained_steps(out)
        trained.write_text(json.dumps(done, indent=2))
    if cfg.mechanism_windows and method.trainer == "fast_train":
        record_mechanism(cfg, bench, method, out)
    if cfg.eval_points == 1 or method.budget == "converged":  # else kept until evaluated
        prune_checkpoints(out / "train/checkpoints")
    steps = done.get("steps", bench.steps(cfg.steps, cfg.batch_size))
    provenance_fields = {"commit": done["commit"]} if "commit" in done else {}
    eval_seed = evaluation_seed(seed)
    env_cfg, suites = bench.evaluation_env_config(method), bench.suite_names()
    if cfg.eval_points == 1 or (method.trainer == "fast_train" and method.budget != "converged"):
        episodes = cfg.eval_episodes
        points = (
            [(steps, checkpoint)]
            if cfg.eval_points == 1
            else [
                (step, step_checkpoint(out, steps, step)) for step in evaluation_steps(steps, cfg.eval_points)
            ]
        )
    else:  # DAgger and a converged run have their final checkpoint only: the last `score_last` points' episodes
        episodes = cfg.eval_episodes * cfg.score_last
        points = [(steps, checkpoint)]
    log_path = out / "evaluations.json"
    evaluations = json.loads(log_path.read_text()) if log_path.exists() else []
    for step, path in tqdm(points, desc=f"evaluating {bench_name}/{method_name}/seed{seed}", unit="ckpt"):
        if any(e["step"] == step for e in evaluations):
            continue
        evaluation = evaluate_point(path, env_cfg, episodes, cfg.eval_batch_size, eval_seed, suites)
        if acts_with_a_prime(method):  # the same checkpoint acting with g alone, on the same episodes
            evaluation["priming"] = evaluate_point(
                path, env_cfg, episodes, cfg.eval_batch_size, eval_seed, suites, PRIMING_ALONE
            )
        evaluations.append({"step": step, **evaluation})
        log_path.write_text(json.dumps(evaluations, indent=2))
        if step != points[-1][0]:
            shutil.rmtree(path.parent)  # the step folder; only the last checkpoint is kept
    score_last = min(cfg.score_last, len(evaluations))
    metrics = {
        "benchmark": bench_name,
        "method": method_name,
        "seed": seed,
        "train_s": train_s,
        **provenance_fields,
        **scored(evaluations, score_last),
        "score_last": score_last,
        **training_record(out, method),
        "environment": environment(),  # of the evaluation; trained.json holds the training's
    }
    if acts_with_a_prime(method) and all("priming" in e for e in evaluations):
        metrics["priming"] = scored([{"step": e["step"], **e["priming"]} for e in evaluations], score_last)
    if (out / MECHANISM_FILE).exists():
        metrics["mechanism_curve"] = json.loads((out / MECHANISM_FILE).read_text())
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics


def scored(evaluations: list[dict], score_last: int) -> dict:
    """The last evaluation's result with the run's score (mean of the last ``score_last``), the final
    return, the evaluation time and the learning curve."""
    last = max(evaluations, key=lambda e: e["step"])
    last = {key: value for key, value in last.items() if key != "priming"}  # scored on its own
    return {
        **last,
        "avg_return": run_score(evaluations, score_last),
        "final_return": last["avg_return"],
        "eval_s": float(sum(e["eval_s"] for e in evaluations)),
        "curve": [
            {"step": e["step"], "avg_return": e["avg_return"], "pc_success": e["pc_success"]}
            for e in sorted(evaluations, key=lambda e: e["step"])
        ],
    }


# a PrimeNet checkpoint acting with its priming module g alone (PrimeNetConfig.inference)
PRIMING_ALONE = {"inference": "priming"}
MECHANISM_FILE = "mechanism.json"  # a run's mechanism curve: diagnostics per saved checkpoint


def acts_with_a_prime(method: Method) -> bool:
    """PrimeNet-family runs: each of their evaluations also scores the same checkpoint's g alone."""
    return method.policy_type == "primenet"


def step_checkpoints(out: Path) -> list[tuple[int, Path]]:
    """(step, pretrained_model folder) of every step checkpoint a fast-train run has saved, by step."""
    folder = out / "train/checkpoints"
    if not folder.exists():
        return []
    steps = [d for d in folder.iterdir() if d.name.isdigit() and d.is_dir() and not d.is_symlink()]
    return sorted((int(d.name), d / "pretrained_model") for d in steps)


def record_mechanism(cfg: SweepConfig, bench: Benchmark, method: Method, out: Path) -> list[dict]:
    """The mechanism curve of a trained run: :func:`~lerobot_primenet.diagnostics.run_diagnostics` at
    every saved checkpoint on ``cfg.mechanism_windows`` windows of the benchmark's demonstrations (window
    seed 0: the same windows for every checkpoint, method and seed). Resumes where it stopped."""
    from ..diagnostics import load_checkpoint, run_diagnostics
    from .copycat_diagnostics import demonstrations

    path = out / MECHANISM_FILE
    curve = json.loads(path.read_text()) if path.exists() else []
    done = {point["step"] for point in curve}
    todo = [(step, ckpt) for step, ckpt in step_checkpoints(out) if step not in done]
    if not todo:
        return curve
    dataset = demonstrations(f"local/{dataset_name(bench, method)}", str(dataset_root(cfg, bench, method)))
    for step, checkpoint in tqdm(todo, desc=f"mechanism {bench.name}/{method.name}", unit="ckpt"):
        policy, preprocessor, postprocessor = load_checkpoint(checkpoint)
        report = run_diagnostics(
            policy,
            preprocessor,
            postprocessor,
            dataset,
            cfg.mechanism_windows,
            seed=0,
            **bench.env_task.diagnostics_options,
        )
        curve = sorted([*curve, {"step": step, **report}], key=lambda point: point["step"])
        path.write_text(json.dumps(curve, indent=2))
    return curve


def trained_steps(out: Path) -> int:
    """The step of a fast-train run's last checkpoint."""
    return int((out / "train/checkpoints/last").resolve().name)


def training_record(out: Path, method: Method) -> dict:
    """What a run's metrics keep of how it trained beyond the steps: an equal-compute run's budget, a
    converged run's held-out loss curve and its best step."""
    record: dict = {}
    if method.budget == "equal_compute":
        record["budget"] = json.loads((out / "config.json").read_text())["budget"]
    if method.budget == "converged":
        from lerobot.utils.constants import TRAINING_STATE_DIR

        from ..fast_train import FAST_TRAIN_STATE

        state = out / "train/checkpoints/last" / TRAINING_STATE_DIR / FAST_TRAIN_STATE
        rule = json.loads(state.read_text())["early_stopping"]["state"]
        record.update(validation_curve=rule["history"], best_step=rule["best_step"])
    return record


def step_checkpoint(out: Path, total: int, step: int) -> Path:
    """The pretrained_model folder of a fast-train run's checkpoint at ``step`` (of ``total``)."""
    from lerobot.common.train_utils import get_step_checkpoint_dir

    return get_step_checkpoint_dir(out / "train", total, step) / "pretrained_model"


def _policy_flags(overrides: dict, prefix: str = "--policy.") -> list[str]:
    return [f"{prefix}{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in overrides.items()]


def fast_train_command(
    cfg, bench, method, seed, root, overrides, out, steps: int, early_stopping: dict | None = None
) -> tuple[list[str], Path]:
    """``lerobot_primenet.fast_train`` (lerobot-train's flags, plus ``--early_stopping.*``) for ``steps``
    steps, and where its checkpoint lands. Checkpoints are written at every evaluation point
    (``eval_points`` > 1, not for a converged run: it is evaluated where it stopped) or every
    ``checkpoint_every`` steps."""
    if cfg.eval_points > 1 and not early_stopping:
        save_freq = evaluation_steps(steps, cfg.eval_points)[0]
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
        *_policy_flags(early_stopping or {}, "--early_stopping."),
    ]
    return command, out / "train/checkpoints/last/pretrained_model"


def env_flags(env_cfg) -> list[str]:
    """``--env.type=<type>`` and one ``--env.<field>=<value>`` flag per field of ``env_cfg`` that differs
    from its type's default (the fields its ``__post_init__`` derives are left out)."""
    ours, default = draccus.encode(env_cfg), draccus.encode(type(env_cfg)())
    flags = [f"--env.type={env_cfg.type}"]
    for key, value in ours.items():
        if key in ("type", *DERIVED_ENV_FIELDS) or value == default.get(key):
            continue
        flags.append(f"--env.{key}={value if isinstance(value, str) else json.dumps(value)}")
    return flags


def dagger_command(cfg, bench, method, seed, root, overrides, out) -> tuple[list[str], Path]:
    """``lerobot_primenet.dagger`` on the benchmark's demonstrations: rounds + 1 training passes that
    together take the sweep's ``steps``, so DAgger gets the same gradient budget as every offline method.
    The learner is rolled out in the env the demonstrations were recorded in and labelled by their expert."""
    rounds = int(method.dagger.get("rounds", 4))
    command = [
        sys.executable,
        "-m",
        "lerobot_primenet.dagger",
        f"--dataset_root={root}",
        f"--repo_id=local/{dataset_name(bench, method)}",
        f"--output_dir={out / 'train'}",
        *env_flags(bench.recording_env_config(method)),
        f"--expert={bench.expert_choice}",
        f"--policy_type={method.policy_type}",
        f"--policy_overrides={json.dumps(overrides)}",
        f"--rounds={rounds}",
        f"--query_budget={int(method.dagger.get('query_budget', 8000))}",
        *(
            [f"--epochs_per_pass={bench.epochs // (rounds + 1)}"]
            if bench.epochs is not None
            else [f"--steps_per_round={cfg.steps // (rounds + 1)}"]
        ),
        f"--batch_size={cfg.batch_size}",
        f"--seed={seed}",
    ]
    return command, out / "train/pretrained_model"
