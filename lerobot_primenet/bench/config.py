"""A sweep's configuration: benchmarks x methods x seeds under one budget rule, and where its runs live.

Config file (JSON): ``{"out": ..., "seeds": [...], "steps": ..., "batch_size": ..., "eval_episodes": ...,
"eval_points"?, "score_last"?, "checkpoint_every"?, "compare_with"?, "benchmarks": [...], "methods": [...]}``
(the fields are documented on :class:`SweepConfig`, :class:`Benchmark` and :class:`Method`). The same
data, budget rule, seeds and evaluation episodes for every method.

Benchmarks and methods are named pieces: ``"primenet"`` is ``configs/methods/primenet.json`` and
``"hopper_noisy_velocity"`` is ``configs/tasks/hopper_noisy_velocity.json`` (folders beside the sweep's
file). ``{"use": "<piece>", <field>: <value>, ...}`` takes a piece and changes some of its fields; dict
fields (``overrides``, ``policy_overrides``, ``env_options`` ...) are merged key by key. A piece may
itself ``use`` another, and a full definition without ``use`` is accepted too.
``"compare_with": {"results": "eval/results/bench_mujoco", "methods": ["vanilla_bc", "primenet"]}`` adds
those methods' rows from another sweep's ``results.json`` to the table (checked to share the benchmarks'
data and evaluation, the seeds, steps, batch size and episodes; not the plugin's training flags), so a
sweep of stock policies is read beside the plugin's methods.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lerobot.envs import EnvConfig

    from ..tasks import Task

TASK_PIECES = "tasks"
METHOD_PIECES = "methods"
MAX_PIECE_DEPTH = 8

BUDGETS = ("steps", "equal_compute", "converged")
# held-out demonstrations (a "converged" budget's early stopping) are recorded with this seed
VALIDATION_SEED = 1


def evaluation_seed(seed: int) -> int:
    """The reset seed of a run's first held-out evaluation episode (episode ``i``: this + ``i``), far from
    every recording's seeds (0, 1, ...)."""
    return 100_000 + 1000 * seed


def benchmark_steps(sweep_steps: int, batch_size: int, frames: int, epochs: int | None) -> int:
    """Gradient steps of a benchmark's runs: ``epochs * ceil(frames / batch_size)``, or the sweep's
    ``steps`` where the benchmark sets no epochs (also for the benchmark dicts of a saved results.json)."""
    return sweep_steps if epochs is None else epochs * -(-frames // batch_size)


@dataclass
class Benchmark:
    name: str
    env: str = "mujoco_pomdp"  # or "urban_driving"
    task: str = "Hopper-v5"
    pomdp: str = "positions_only"
    frames: int = 20_000  # demonstration transitions (paper: Hopper 20k, HalfCheetah / Ant 10k)
    episode_length: int | None = None  # evaluation and recording time limit; None = the task's
    # "shipped" expert, or "random" (smoke runs only); another name (driving: "rule", MetaWorld: "scripted")
    # labels the env type's own privileged expert
    demonstrator: str = "shipped"
    # name of the shipped expert (lerobot_primenet/experts/shipped/<name>.json); "" = the task's SAC
    # expert (named after the task)
    expert: str = ""
    # extra env-config fields of the task, for recording and evaluation alike, e.g. mujoco_pomdp's
    # {"contact_forces": true} (Ant's 105-dim observation) or {"frame_skip": 1}, urban_driving's
    # {"signals": "heads", "frame_height": 40} (the camera-like frame) or {"fps": 15}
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
    # the evaluation suites a run is scored in (urban_driving: traffic levels); empty = all of the env
    # type's (mujoco_pomdp has one)
    suites: list[str] = field(default_factory=list)

    @property
    def env_task(self) -> Task:
        """The env type's task (what recording, evaluation and reports need from it)."""
        from ..tasks import get_task

        return get_task(self.env)

    def env_config(self, method: Method | None = None) -> EnvConfig:
        """The benchmark's env config, in ``method``'s observation layout if given: the benchmark's fields
        that the env type's config has, its ``env_options`` and the method's ``env_overrides``."""
        task = self.env_task
        fields = {k: getattr(self, k) for k in task.benchmark_fields if getattr(self, k) is not None}
        if method is not None:
            fields.update({k: getattr(method, k) for k in task.method_fields}, **method.env_overrides)
        return task.config(**fields, **self.env_options)

    def recording_env_config(self, method: Method) -> EnvConfig:
        """The env config the demonstrations are recorded in (and DAgger's learner rolls out in)."""
        return self.env_task.demonstration_env(self.env_config(method))

    def evaluation_env_config(self, method: Method) -> EnvConfig:
        """The env config a run is evaluated in (the policy's own layout is read from its checkpoint)."""
        return self.env_task.evaluation_env(self.env_config(method))

    def suite_names(self) -> list[str]:
        """The evaluation suites of this benchmark's runs, in the env type's order."""
        available = list(self.env_task.evaluation_suites(self.env_config()))
        unknown = set(self.suites) - set(available)
        if unknown:
            raise ValueError(
                f"Benchmark {self.name}: unknown suites {sorted(unknown)}; {self.env} has {available}."
            )
        return [name for name in available if not self.suites or name in self.suites]

    @property
    def expert_name(self) -> str:
        return self.expert or self.task

    @property
    def expert_choice(self) -> str:
        """The demonstrator as the recorder and DAgger name it: the env type's shipped expert, or the
        shipped expert ``expert``."""
        return f"shipped:{self.expert}" if self.expert else "shipped"

    def steps(self, sweep_steps: int, batch_size: int) -> int:
        """Gradient steps of every run on this benchmark."""
        return benchmark_steps(sweep_steps, batch_size, self.frames, self.epochs)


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
    # How long the method trains (fast_train only):
    # "steps": the benchmark's gradient steps at the sweep's batch size, the same for every method;
    # "equal_compute": the training seconds of `compute_reference`'s runs on the benchmark (the mean of
    #   their recorded train_s, from this sweep's runs or `compare_with`'s), turned into steps by timing
    #   CALIBRATION_STEPS of this method first (see lerobot_primenet.bench.budget);
    # "converged": until the loss on held-out demonstrations stops improving: `early_stopping` holds
    #   EarlyStoppingConfig fields plus "max_steps" (the cap, default the benchmark's steps) and
    #   "validation_frames" (recorded with another seed; default a tenth of the benchmark's frames).
    budget: str = "steps"
    compute_reference: str = "primenet"
    # policy flags of the "equal_compute" timing run only, so that it times the steps the budget is spent
    # on: VQ-BeT's {"n_vqvae_training_steps": 1} times its GPT phase (its VQ-VAE phase fits the actions
    # alone, far faster per step, so the run takes somewhat less than the budget)
    calibration_overrides: dict = field(default_factory=dict)
    early_stopping: dict = field(default_factory=dict)
    # {policy setting: why}: where a stock LeRobot policy's `overrides` differ from its LeRobot preset
    # (tests/test_stock_presets.py holds every other override to the preset's value)
    deviations: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.env_overrides and self.trainer == "dagger":
            # DAgger's learner rolls out in an env built from its own flags, not from these overrides
            raise ValueError(f"Method {self.name}: env_overrides are not supported with the dagger trainer.")
        if self.budget not in BUDGETS:
            raise ValueError(f"Method {self.name}: unknown budget {self.budget!r}; one of {list(BUDGETS)}.")
        if self.budget != "steps" and self.trainer != "fast_train":
            raise ValueError(f"Method {self.name}: budget {self.budget!r} needs the fast_train trainer.")
        if self.calibration_overrides and self.budget != "equal_compute":
            raise ValueError(
                f"Method {self.name}: calibration_overrides are set but the budget is {self.budget!r} "
                "(only an equal_compute run is timed)."
            )
        if self.early_stopping and self.budget != "converged":
            raise ValueError(f"Method {self.name}: early_stopping is set but the budget is {self.budget!r}.")

    def max_steps(self, bench_steps: int) -> int:
        """The step cap of a "converged" run (the planned steps of any other)."""
        return int(self.early_stopping.get("max_steps", bench_steps))

    def validation_frames(self, bench_frames: int) -> int:
        return int(self.early_stopping.get("validation_frames", max(1, bench_frames // 10)))

    def early_stopping_flags(self) -> dict:
        """The ``--early_stopping.*`` settings given to fast_train (the sweep adds the dataset's path)."""
        return {k: v for k, v in self.early_stopping.items() if k not in ("max_steps", "validation_frames")}


@dataclass
class Reference:
    """Rows of another sweep shown beside this one's: its results folder and which of its methods."""

    results: str
    methods: list[str]


def row_name(rows: dict, method: str) -> str | None:
    """The name of a benchmark's row of ``method``: the sweep's own, else the one taken from its
    ``compare_with`` sweep (``<method> (<folder>)``); None where it has neither."""
    if method in rows:
        return method
    return next((name for name in rows if name.startswith(f"{method} (")), None)


# SweepConfig fields added after sweeps were committed, recorded only where a sweep sets them
RECORDED_IF_SET = {"mechanism_windows": 0}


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
    # demonstration windows of the mechanism curves (0: none): at every checkpoint a fast-train run
    # saves, the copycat diagnostics (do(x), do(zeta) for PrimeNet, the a(t-1) probe) on the same windows
    # of the benchmark's demonstrations, in the run's mechanism.json
    mechanism_windows: int = 0

    def __post_init__(self) -> None:
        methods = {m.name for m in self.methods}
        for bench in self.benchmarks:
            unknown = set(bench.method_overrides) - methods
            if unknown:
                raise ValueError(
                    f"Benchmark {bench.name}: method_overrides name unknown methods {sorted(unknown)}."
                )
        if self.mechanism_windows < 0:
            raise ValueError(f"mechanism_windows must be >= 0, got {self.mechanism_windows}.")
        if not 1 <= self.score_last <= self.eval_points:
            raise ValueError(
                f"score_last must be between 1 and eval_points={self.eval_points}, got {self.score_last}."
            )

    @classmethod
    def load(cls, path: str | Path, out: str | Path | None = None) -> SweepConfig:
        """The config file's sweep, its benchmark and method pieces resolved (see :func:`compose`);
        ``out`` (if given) replaces its results folder."""
        path = Path(path)
        raw = json.loads(path.read_text())
        if out is not None:
            raw["out"] = str(out)
        raw["benchmarks"] = [Benchmark(**compose(b, path.parent / TASK_PIECES)) for b in raw["benchmarks"]]
        raw["methods"] = [Method(**compose(m, path.parent / METHOD_PIECES)) for m in raw["methods"]]
        if raw.get("compare_with") is not None:
            raw["compare_with"] = Reference(**raw["compare_with"])
        return cls(**raw)

    def record(self) -> dict:
        """The sweep as its results.json keeps it: every field, except the :data:`RECORDED_IF_SET` ones at
        their defaults (so the record of a sweep made before such a field existed stays the same)."""
        record = asdict(self)
        for name, default in RECORDED_IF_SET.items():
            if record[name] == default:
                del record[name]
        return record

    def benchmark(self, name: str) -> Benchmark:
        return _named(self.benchmarks, name, "benchmark")

    def seeds_of(self, method: Method) -> list[int]:
        return self.seeds if method.seeds is None else method.seeds

    def method(self, name: str) -> Method:
        return _named(self.methods, name, "method")


def _named(items: list, name: str, kind: str):
    """The item of ``items`` called ``name``; an unknown name is refused with the known ones."""
    for item in items:
        if item.name == name:
            return item
    raise ValueError(f"The sweep has no {kind} {name!r}; it has {sorted(i.name for i in items)}.")


def run_dir(cfg: SweepConfig, bench: str, method: str, seed: int) -> Path:
    return Path(cfg.out) / "runs" / bench / method / f"seed{seed}"


TRAINED_FILE = "trained.json"  # a run folder's record of its finished training


def trained_checkpoint(run: Path) -> Path:
    """The checkpoint that the run folder's ``trained.json`` names, relative to the run folder. An older
    record's absolute path that does not exist here is read as the same place under ``run``."""
    path = Path(json.loads((run / TRAINED_FILE).read_text())["checkpoint"])
    if not path.is_absolute():
        return run / path
    if path.exists() or run.name not in path.parts:
        return path
    inside = path.parts[len(path.parts) - path.parts[::-1].index(run.name) :]
    return run.joinpath(*inside)


def dataset_name(bench: Benchmark, method: Method) -> str:
    """One dataset per observation layout: the default one (``agent_pos``, no env overrides) is named
    after the benchmark, others get the keys and overrides appended."""
    parts = [] if list(method.observation_keys) == ["agent_pos"] else ["+".join(method.observation_keys)]
    parts += [f"{k}={json.dumps(v)}" for k, v in sorted(method.env_overrides.items())]
    return "__".join([bench.name, *parts])


def dataset_root(cfg: SweepConfig, bench: Benchmark, method: Method, split: str = "train") -> Path:
    """Where a benchmark's demonstrations in the method's layout live; ``split="validation"``: the
    held-out demonstrations of a "converged" budget."""
    name = dataset_name(bench, method)
    return Path(cfg.out) / "datasets" / (name if split == "train" else f"{name}__{split}")


def merge(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` applied; nested dicts are merged key by key (base's keys first)."""
    merged = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def compose(entry: str | dict, pieces: Path, depth: int = 0) -> dict:
    """A benchmark or method entry of a sweep file with its pieces resolved: a piece's name, a dict that
    ``use``-s a piece (its other fields change the piece's), or a full definition."""
    if isinstance(entry, str):
        entry = {"use": entry}
    if "use" not in entry:
        return dict(entry)
    if depth >= MAX_PIECE_DEPTH:
        raise ValueError(f"Pieces under {pieces} use each other in a loop (at {entry['use']!r}).")
    changes = dict(entry)
    name = changes.pop("use")
    path = pieces / f"{name}.json"
    if not path.exists():
        known = sorted(p.stem for p in pieces.glob("*.json"))
        raise FileNotFoundError(f"No piece {name!r}: {path} does not exist; pieces there: {known}.")
    return merge(compose(json.loads(path.read_text()), pieces, depth + 1), changes)
