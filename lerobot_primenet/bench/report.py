"""A sweep's report: mean ± std over seeds (ddof=1) per benchmark and method from the runs' metrics,
written as ``results.json`` and ``table.md`` (with the benchmark's headroom), ``returns.png``,
``curves.png`` (evaluations during training) and ``validation_loss.png`` (the held-out loss of the runs
trained to convergence, with the step each one stopped at)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from ..common.provenance import provenance
from ..common.tables import markdown_lines, mean_pm_std
from ..policies import METHODS
from .config import Benchmark, SweepConfig, row_name, run_dir
from .demonstrator import read_demonstrator
from .model_size import update_model_sizes
from .stats import seed_std
from .training_log import diverged_note, final_training_loss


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
    sizes = update_model_sizes(cfg)
    for bench in cfg.benchmarks:
        reference = expert_return(bench.expert_name) if bench.demonstrator == "shipped" else None
        for method in cfg.methods:
            runs = [run_dir(cfg, bench.name, method.name, s) / "metrics.json" for s in cfg.seeds_of(method)]
            metrics = [json.loads(p.read_text()) for p in runs if p.exists()]
            if not metrics:
                continue
            parameters = sizes.get(bench.name, {}).get(method.name)
            extra = {} if parameters is None else {"parameters": parameters}
            # the plugin's methods share BC's loss on the action, so their final losses compare; a stock
            # policy's loss is its own objective (VQ-BeT weights its offset term 10000x) and is not kept
            losses = [final_training_loss(p.with_name("run.log")) for p in runs if p.exists()]
            if method.policy_type in METHODS and any(loss is not None for loss in losses):
                extra["final_losses"] = losses
            if method.budget != "steps":  # its steps came from a time budget or a stopping rule
                extra["steps_trained"] = [int(m["step"]) for m in metrics]
            table.setdefault(bench.name, {})[method.name] = {
                **method_entry(bench, metrics, reference),
                **extra,
            }
            primed = [alone for alone in map(priming_alone_metrics, metrics) if alone is not None]
            if primed:  # the same checkpoints acting with PrimeNet's g alone: a row of its own
                table[bench.name][priming_row(method.name)] = method_entry(bench, primed, reference)
    for bench_name, rows in reference_rows(cfg).items():
        if bench_name in table:  # beside this sweep's own runs only; "Not run yet" stays true
            table[bench_name].update(rows)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = provenance(f"python -m lerobot_primenet.bench.sweep --config={cfg_path}", [])
    (out / "results.json").write_text(
        json.dumps({**meta, "config": cfg.record(), "results": table}, indent=2)
    )
    (out / "table.md").write_text(
        render_table(cfg, table) + f"\n`{meta['command']}` at commit {meta['commit']}, {meta['date']}\n"
    )
    plot(
        table,
        out / "returns.png",
        {b.name: headline_label(b) for b in cfg.benchmarks if per_suite(b)},
    )
    if any("curves" in e for rows in table.values() for e in rows.values()):
        plot_curves(table, out / "curves.png")
    if any("validation_curves" in e for rows in table.values() for e in rows.values()):
        plot_validation_curves(table, out / "validation_loss.png")
    if any("mechanism_curves" in e for rows in table.values() for e in rows.values()):
        plot_mechanism_curves(table, out / "mechanism.png")
    return table


def method_entry(bench: Benchmark, metrics: list[dict], reference: float | None) -> dict:
    """One row of a benchmark's table from its runs' metrics: mean ± std over seeds (per evaluation
    suite where the env type has them), normalised by the demonstrator's return ``reference``, with the
    learning, validation and mechanism curves the runs have."""
    if per_suite(bench):
        entry = suite_entry(bench, metrics)
    else:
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
        if any("validation_curve" in m for m in metrics):
            entry["validation_curves"] = {
                str(m.get("seed")): {"best_step": m["best_step"], "curve": m["validation_curve"]}
                for m in metrics
                if "validation_curve" in m
            }
    if any("mechanism_curve" in m for m in metrics):
        entry["mechanism_curves"] = {
            str(m.get("seed")): m["mechanism_curve"] for m in metrics if "mechanism_curve" in m
        }
    return entry


def priming_row(method: str) -> str:
    """The table row of a PrimeNet-family method's checkpoints acting with g alone."""
    return f"{method}, g alone"


def priming_alone_metrics(metrics: dict) -> dict | None:
    """A run's metrics as its checkpoints acting with g alone scored them (the run's seed, commit and
    training time kept), or None where the run has no such evaluation."""
    if "priming" not in metrics:
        return None
    kept = {k: metrics[k] for k in ("seed", "commit", "train_s") if k in metrics}
    return {**metrics["priming"], **kept}


def _commits(metrics: list[dict]) -> dict:
    commits = sorted({m["commit"] for m in metrics if "commit" in m})
    return {"commits": commits} if commits else {}


SHARED_SETTINGS = ("seeds", "steps", "batch_size", "eval_episodes")
# benchmark fields that set how methods train, not the data or the evaluation: a sweep of stock policies
# leaves out the plugin's protocol flags and its baselines' settings
TRAINING_FIELDS = ("policy_overrides", "method_overrides")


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
        shared = (ours.keys() & other.keys()) - set(TRAINING_FIELDS)
        differ = sorted(k for k in shared if ours[k] != other[k])
        if differ:
            raise ValueError(f"compare_with {ref.results}: benchmark {bench.name} differs in {differ}.")
        for method in ref.methods:
            entry = theirs["results"].get(bench.name, {}).get(method)
            if entry is not None:
                rows.setdefault(bench.name, {})[f"{method} ({label})"] = entry
    return rows


def _row_names(cfg: SweepConfig, entries: list[dict]) -> list[str]:
    """The sweep's own methods (each followed by its g-alone row, where it has one), then any rows taken
    from its ``compare_with`` sweep."""
    names = {n for e in entries for n in e}
    own = [n for m in cfg.methods for n in (m.name, priming_row(m.name)) if n == m.name or n in names]
    return own + list(dict.fromkeys(n for e in entries for n in e if n not in own))


def per_suite(bench: Benchmark) -> bool:
    """Whether the benchmark's env type reports its own metrics per evaluation suite (driving: NoCrash's
    per traffic level) instead of one return."""
    return bool(bench.env_task.suite_metrics)


def headline_label(bench: Benchmark) -> str:
    """What a per-suite benchmark's single number (its first suite metric, averaged over suites) is."""
    task = bench.env_task
    return f"{next(iter(task.suite_metrics.values()))[0]} (mean over {task.suite_label}s)"


def suite_entry(bench: Benchmark, metrics: list[dict]) -> dict:
    """Per evaluation suite: mean ± std over seeds of each of the task's suite metrics."""
    task, suites = bench.env_task, bench.suite_names()
    entry = {
        "seeds": len(metrics),
        "seed_values": [m.get("seed") for m in metrics],
        **_commits(metrics),
        "train_s_mean": float(np.mean([m["train_s"] for m in metrics])),
    }
    for suite in suites:
        for key in task.suite_metrics:
            values = np.array([task.suite_metric(m["levels"][suite], key) for m in metrics], dtype=float)
            known = values[np.isfinite(values)]  # a metric a seed has no value of (NaN) is left out
            entry[f"{suite}/{key}"] = {
                "mean": float(known.mean()) if len(known) else None,
                "std": seed_std(known),
                "values": [float(v) if np.isfinite(v) else None for v in values],
            }
    # the plot's single number: the headline metric averaged over suites
    headline = next(iter(task.suite_metrics))
    per_seed = np.array([[task.suite_metric(m["levels"][s], headline) for s in suites] for m in metrics])
    entry["returns"] = per_seed.mean(axis=1).tolist()
    entry["return_mean"] = float(per_seed.mean())
    entry["return_std"] = seed_std(per_seed.mean(axis=1))
    return entry


def _suite_cell(stat: dict | None, decimals: int) -> str | None:
    return None if stat is None or stat["mean"] is None else f"{stat['mean']:.{decimals}f}"


def render_suite_table(cfg: SweepConfig, bench: Benchmark, results: dict) -> str:
    """The task's metrics per evaluation suite (driving: CARLA NoCrash's layout, % success, % timeout,
    % collision, % off-road, % route progress and red lights run per route, per traffic level). An entry
    from an older results.json without a metric shows "–" there."""
    task, suites = bench.env_task, bench.suite_names()
    headline, *others = task.suite_metrics
    rows = []
    for name in _row_names(cfg, [results]):
        e = results.get(name)
        if e is None:
            continue
        row = {"method": name}
        for suite in suites:
            stat = e[f"{suite}/{headline}"]
            row[(suite, headline)] = mean_pm_std(stat["mean"], stat["std"])
            for key in others:
                row[(suite, key)] = _suite_cell(e.get(f"{suite}/{key}"), task.suite_metrics[key][1])
        rows.append({**row, "train s": f"{e['train_s_mean']:.0f}", "params": _parameters_cell(e)})
    demonstrated = read_demonstrator(cfg.out).get(bench.name)
    if demonstrated:  # the expert on the same held-out episodes (bench.demonstrator)
        row = {"method": f"demonstrator ({demonstrated['demonstrator']})"}
        for suite in suites:
            for key, (_, decimals) in task.suite_metrics.items():
                value = _demonstrator_metric(task, demonstrated["suites"][suite], key)
                row[(suite, key)] = None if value is None else f"{value:.{decimals}f}"
        rows.append(row)
    header = {
        (suite, key): f"{suite} {title}" if key == headline else title
        for suite in suites
        for key, (title, _) in task.suite_metrics.items()
    }
    columns = ["method", *header, "train s", *(["params"] if _has_sizes([results]) else [])]
    frame = pd.DataFrame(rows, columns=columns).rename(columns=header)
    lines = [
        f"{bench.name}: mean ± std (ddof=1) over seeds {cfg.seeds}, {cfg.eval_episodes} {task.episode_label} "
        f"per {task.suite_label} ({training_budget(cfg, bench)}, batch {cfg.batch_size}"
        + (f"; {PARAMS_NOTE})" if _has_sizes([results]) else ")"),
        "",
        *markdown_lines(frame),
        *_suite_headroom(bench, results, demonstrated),
    ]
    return "\n".join(lines) + "\n"


def _demonstrator_metric(task, summary: dict, key: str) -> float | None:
    """Suite metric ``key`` of the demonstrator's summary (success %, return, steps to success); None
    where the summary has no such metric (the env type's rollout metrics are the policies' alone)."""
    try:
        value = task.suite_metric(summary, key)
    except KeyError:
        return None
    return float(value) if np.isfinite(value) else None


def _suite_headroom(bench: Benchmark, results: dict, demonstrated: dict | None) -> list[str]:
    """Vanilla BC's share of the demonstrator's headline metric per suite, where both are known."""
    bc = results.get(row_name(results, "vanilla_bc"))
    if not demonstrated or not bc:
        return []
    task, headline = bench.env_task, next(iter(bench.env_task.suite_metrics))
    shares = []
    for suite in bench.suite_names():
        expert = _demonstrator_metric(task, demonstrated["suites"][suite], headline)
        if expert:
            shares.append(f"{suite} {bc[f'{suite}/{headline}']['mean'] / expert:.2f}")
    title = task.suite_metrics[headline][0]
    return (
        ["", f"BC / demonstrator ({title}; the demonstrator on the same episodes): {', '.join(shares)}."]
        if shares
        else []
    )


def training_budget(cfg: SweepConfig, bench: Benchmark) -> str:
    """A benchmark's gradient steps per run, with the epochs they come from where it sets them."""
    steps = bench.steps(cfg.steps, cfg.batch_size)
    return f"{steps} steps" if bench.epochs is None else f"{bench.epochs} epochs = {steps} steps"


def render_table(cfg: SweepConfig, table: dict) -> str:
    suite_tables = [
        render_suite_table(cfg, b, table[b.name]) for b in cfg.benchmarks if per_suite(b) and b.name in table
    ]
    benches = [b for b in cfg.benchmarks if b.name in table and not per_suite(b)]
    demonstrators = {b.name: b.demonstrator for b in cfg.benchmarks if b.name in table}
    footer = [
        *_incomplete_note(cfg, table),
        *diverged_note(table),
        f"Demonstrators: {demonstrators}.",
        *_commits_note(table),
    ]
    if not benches:
        return "\n".join([*suite_tables, *footer]) + "\n"
    budget = (
        f"{cfg.steps} steps"
        if all(b.epochs is None for b in benches)
        else "; ".join(f"{b.name} {training_budget(cfg, b)}" for b in benches)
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
        "train s = wall time of the training command per run"
        + (f"; {PARAMS_NOTE})" if _has_sizes([table[b.name] for b in benches]) else ")"),
    ]
    for start in range(0, len(benches), BENCHMARKS_PER_TABLE):
        lines += ["", *_returns_table(cfg, table, benches[start : start + BENCHMARKS_PER_TABLE])]
    lines += ["", *_headroom_table(cfg, table, benches)]
    return "\n".join([*lines, "", *suite_tables, "", *footer]) + "\n"


HEADROOM_ROWS = ("vanilla_bc", "dagger")
HEADROOM_COLUMNS = ["benchmark", "demonstrator", "its return", "BC / expert", "BC / DAgger"]


def _headroom_table(cfg: SweepConfig, table: dict, benches: list[Benchmark]) -> list[str]:
    """How much room a benchmark leaves for the copycat problem: the demonstrator's return and vanilla
    BC's share of it and of DAgger's (the paper's BC reaches 26-35% of DAgger on Hopper / HalfCheetah),
    from the sweep's own rows or those of its ``compare_with`` sweep."""
    rows = []
    for bench in benches:
        rows_here = table[bench.name]
        bc, dagger = (rows_here.get(row_name(rows_here, name)) for name in HEADROOM_ROWS)
        expert = expert_return(bench.expert_name) if bench.demonstrator == "shipped" else None
        rows.append(
            {
                "benchmark": bench.name,
                "demonstrator": bench.expert_name if bench.demonstrator == "shipped" else bench.demonstrator,
                "its return": f"{expert:.0f}" if expert else None,
                "BC / expert": f"{bc['return_mean'] / expert:.2f}" if bc and expert else None,
                "BC / DAgger": f"{bc['return_mean'] / dagger['return_mean']:.2f}" if bc and dagger else None,
            }
        )
    return markdown_lines(pd.DataFrame(rows, columns=HEADROOM_COLUMNS))


def _extra_seeds(cfg: SweepConfig) -> str:
    extra = [f"{m.name} {m.seeds}" for m in cfg.methods if m.seeds is not None and m.seeds != cfg.seeds]
    return f" ({'; '.join(extra)})" if extra else ""


def run_commits(table: dict) -> list[str]:
    """The commits a table's runs were trained at (runs made before commits were recorded have none)."""
    return sorted({c for rows in table.values() for e in rows.values() for c in e.get("commits", [])})


def _commits_note(table: dict) -> list[str]:
    commits = run_commits(table)
    return [f"Runs trained at commit(s): {', '.join(commits)}."] if commits else []


def _incomplete_note(cfg: SweepConfig, table: dict) -> list[str]:
    """Say which benchmarks and methods have no finished run and which entries average fewer seeds than
    the sweep names (a sweep still running, or failed runs), so a partial table cannot pass for a full one."""
    own = {name: len(cfg.seeds_of(m)) for m in cfg.methods for name in (m.name, priming_row(m.name))}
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
RETURN_CELLS = ("return", "norm.", "train s")  # per benchmark, and "params" where the sweep has sizes
PARAMS_NOTE = "params = the number of weights in the method's model (`model_sizes.json`)"


def _has_sizes(results: list[dict]) -> bool:
    """Whether any row of these benchmarks' results states its model size."""
    return any("parameters" in e for rows in results for e in rows.values())


def _parameters_cell(entry: dict) -> str | None:
    return f"{entry['parameters']:,}" if "parameters" in entry else None


def _returns_table(cfg: SweepConfig, table: dict, benches: list[Benchmark]) -> list[str]:
    """One Markdown table: a row per method, return / normalised return / train s per benchmark."""
    rows = []
    for name in _row_names(cfg, [table[b.name] for b in benches]):
        row = {"method": name}
        for bench in benches:
            e = table[bench.name].get(name)
            if e is None:
                continue
            row[(bench.name, "return")] = mean_pm_std(e["return_mean"], e["return_std"])
            if "normalized_mean" in e:
                row[(bench.name, "norm.")] = mean_pm_std(e["normalized_mean"], e["normalized_std"], 2)
            row[(bench.name, "train s")] = f"{e['train_s_mean']:.0f}"
            row[(bench.name, "params")] = _parameters_cell(e)
        rows.append(row)
    cells = RETURN_CELLS + (("params",) if _has_sizes([table[b.name] for b in benches]) else ())
    header = {(b.name, k): f"{b.name} return" if k == "return" else k for b in benches for k in cells}
    return markdown_lines(pd.DataFrame(rows, columns=["method", *header]).rename(columns=header))


def plot(table: dict, path: Path, ylabels: dict | None = None) -> None:
    """Per benchmark, each method's mean score over seeds (bar, ± std), each seed's (dots) and the
    demonstrator's return (dashed), when the benchmark has one."""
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
        for index, name in enumerate(names):  # each seed's value
            seeds = methods[name].get("returns", [])
            ax.scatter([index] * len(seeds), seeds, s=8, color="black", zorder=3)
        expert = next((e["expert_return"] for e in methods.values() if "expert_return" in e), None)
        if expert:
            ax.axhline(expert, color="black", linestyle="--", linewidth=1, label="demonstrator")
            ax.legend(fontsize=7, loc="best")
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
        _label(ax, bench, "return")
    _save_curves(fig, axes, path)


def plot_validation_curves(table: dict, path: Path) -> None:
    """Early stopping's record: per benchmark, each converged row's held-out loss at every validation of
    each seed (line), and the best step of each seed, where its checkpoint was kept (a marker)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    benches = {b: rows for b, rows in table.items() if any("validation_curves" in e for e in rows.values())}
    fig, axes = plt.subplots(1, len(benches), figsize=(5 * len(benches), 3.8), squeeze=False)
    for ax, (bench, rows) in zip(axes[0], benches.items(), strict=True):
        converged = [(n, e) for n, e in rows.items() if "validation_curves" in e]
        for index, (name, entry) in enumerate(converged):
            color = f"C{index % 10}"
            for k, run in enumerate(entry["validation_curves"].values()):
                steps = [p["step"] for p in run["curve"]]
                losses = [p["val_loss"] for p in run["curve"]]
                ax.plot(steps, losses, color=color, alpha=0.7, label=name if k == 0 else None)
                best = steps.index(run["best_step"]) if run["best_step"] in steps else None
                if best is not None:
                    ax.scatter([steps[best]], [losses[best]], color=color, marker="v", zorder=3)
        _label(ax, bench, "held-out loss (best step marked)")
        ax.set_yscale("log")
    _save_curves(fig, axes, path)


# diagnostics of the mechanism curves (report key, axis label), one panel each
MECHANISM_PANELS = (
    ("dozeta_effect", "do(zeta) effect"),
    ("dox_action_change", "do(x) action change (/ std)"),
    ("probe_r2_prev_action_from_embedding", "probe R² a(t-1) from embedding"),
)


def plot_mechanism_curves(table: dict, path: Path) -> None:
    """Whether and when f follows its prime or the history: a row of panels per benchmark (do(zeta),
    do(x), the a(t-1) probe), each method's mean over seeds at every checkpoint (line) and each seed's
    value (dots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    benches = {b: rows for b, rows in table.items() if any("mechanism_curves" in e for e in rows.values())}
    fig, axes = plt.subplots(
        len(benches),
        len(MECHANISM_PANELS),
        figsize=(4.5 * len(MECHANISM_PANELS), 3.5 * len(benches)),
        squeeze=False,
    )
    for row, (bench, rows) in zip(axes, benches.items(), strict=True):
        drawn = [(n, e) for n, e in rows.items() if "mechanism_curves" in e]
        for ax, (key, ylabel) in zip(row, MECHANISM_PANELS, strict=True):
            for index, (name, entry) in enumerate(drawn):
                points = pd.DataFrame(
                    [
                        {"step": p["step"], "value": p[key]}
                        for c in entry["mechanism_curves"].values()
                        for p in c
                        if key in p
                    ]
                )
                if points.empty:
                    continue
                color = f"C{index % 10}"
                ax.scatter(points["step"], points["value"], s=6, color=color, alpha=0.4)
                mean = points.groupby("step")["value"].mean()
                ax.plot(mean.index, mean.values, color=color, label=name)
            _label(ax, bench, ylabel)
    _save_curves(fig, axes, path)


def _label(ax, bench: str, ylabel: str) -> None:
    ax.set_title(bench)
    ax.set_xlabel("gradient steps")
    ax.set_ylabel(ylabel)


def _save_curves(fig, axes, path: Path) -> None:
    """One legend (on the last panel), then the figure to ``path``."""
    import matplotlib.pyplot as plt

    axes[0][-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
