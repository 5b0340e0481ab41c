"""The task registry: the tools look an env type's task up by its config's type, so an env type defined
here -- its gym env, its ``EnvConfig`` and one :func:`register_task` -- records, trains and evaluates with
nothing else changed."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np
import pytest
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_primenet.tasks import TASKS, RecordingEnv, Task, get_task, make_env, register_task

TOY_GYM_ID = "lerobot_primenet_test/ToyReach-v0"


class ToyReach(gym.Env):
    """A point on a line, steered to 0; the policy sees its position, the expert its true state."""

    metadata = {"render_modes": [], "render_fps": 10}
    task_description = "toy reach"

    def __init__(self, episode_length: int = 20, render_mode=None):
        self._max_episode_steps = episode_length
        self.observation_space = gym.spaces.Dict(
            {"agent_pos": gym.spaces.Box(-np.inf, np.inf, (1,), np.float32)}
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = self.np_random.uniform(-1, 1, 1).astype(np.float32), 0
        return {"agent_pos": self.x.copy()}, {"true_observation": self.x.copy(), "is_success": False}

    def step(self, action):
        self.x = (self.x + 0.1 * np.clip(action, -1, 1)).astype(np.float32)
        self.t += 1
        success = bool(abs(self.x[0]) < 0.05)
        info = {"true_observation": self.x.copy(), "is_success": success}
        return (
            {"agent_pos": self.x.copy()},
            -float(abs(self.x[0])),
            False,
            self.t >= self._max_episode_steps,
            info,
        )


@EnvConfig.register_subclass("toy_reach_test")
@dataclass
class ToyReachEnv(EnvConfig):
    task: str | None = "ToyReach"
    fps: int = 10
    episode_length: int = 20
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(1,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(1,)),
        }
    )
    features_map: dict[str, str] = field(default_factory=lambda: {ACTION: ACTION, "agent_pos": OBS_STATE})

    @property
    def gym_id(self) -> str:
        return TOY_GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        return {"episode_length": self.episode_length}


class ToyReachTask(Task):
    env_type = "toy_reach_test"
    benchmark_fields = ("episode_length",)
    suite_label = "start side"
    suite_metrics = {"pc_success": ("success %", 0), "toy_episodes": ("episodes", 0)}

    def recording(self, env_cfg, use_videos=False):
        env = make_env(env_cfg)
        features = {
            OBS_STATE: {"dtype": "float32", "shape": (1,), "names": ["x"]},
            ACTION: {"dtype": "float32", "shape": (1,), "names": ["push"]},
        }
        return RecordingEnv(
            env,
            features,
            lambda obs, info: {OBS_STATE: obs["agent_pos"]},
            lambda obs: obs["agent_pos"],
            "toy reach",
            {"task": env_cfg.task, "episode_length": env_cfg.episode_length},
        )

    def expert(self, env_cfg, name="shipped"):
        return lambda state: np.clip(-5.0 * state, -1.0, 1.0).astype(np.float32)

    def episode_metrics(self, env, n_episodes):
        return {"toy_episodes": n_episodes}

    def evaluation_suites(self, env_cfg):
        """Two suites, so a sweep reports this task per suite."""
        return {"short": replace(env_cfg, episode_length=5), "long": env_cfg}


@pytest.fixture
def toy_task():
    if TOY_GYM_ID not in gym.registry:
        gym.register(id=TOY_GYM_ID, entry_point=ToyReach, disable_env_checker=True)
    task = register_task(ToyReachTask())
    yield task
    TASKS.pop(task.env_type, None)


def test_every_plugin_env_type_has_a_task():
    assert {"mujoco_pomdp", "urban_driving"} <= set(TASKS)
    with pytest.raises(KeyError, match="known: .*mujoco_pomdp"):
        get_task("carla")


def test_a_task_needs_its_env_config_registered_with_lerobot():
    class Unregistered(Task):
        env_type = "not_an_env_type"

    with pytest.raises(ValueError, match="register_subclass\\('not_an_env_type'\\)"):
        register_task(Unregistered())


def test_a_new_task_records_trains_and_evaluates_through_the_registry(toy_task, tmp_path):
    from lerobot.policies import make_policy_config
    from primenet_test_utils import fast_train_in_process

    from lerobot_primenet.bench.evaluate import evaluate_checkpoint, evaluate_suites
    from lerobot_primenet.datasets import expert_actor, read_recording_info, record_dataset

    env_cfg = ToyReachEnv()
    dataset = record_dataset(
        env_cfg, expert_actor(get_task(env_cfg).expert(env_cfg)), "local/toy", tmp_path / "data", 200, seed=0
    )
    assert dataset.num_frames == 200 and dataset.num_episodes == 10
    assert read_recording_info(tmp_path / "data")["env_type"] == "toy_reach_test"

    config = make_policy_config("bc", device="cpu", push_to_hub=False, lr_schedule="constant")
    fast_train_in_process("local/toy", tmp_path / "data", config, tmp_path / "run", steps=300, batch_size=32)
    checkpoint = tmp_path / "run/checkpoints/last/pretrained_model"

    result = evaluate_checkpoint(checkpoint, env_cfg, n_episodes=4, batch_size=2, seed=1000)
    assert result["n_episodes"] == 4 and result["toy_episodes"] == 4
    # standing still on the same seeded episodes scores -|x0| at each of the 20 steps
    still = [-20 * abs(float(ToyReach().reset(seed=1000 + i)[0]["agent_pos"][0])) for i in range(4)]
    assert result["avg_return"] > np.mean(still) / 2
    assert set(evaluate_suites(checkpoint, env_cfg, 2, 2, 1000)) == {"short", "long"}


def test_a_new_task_runs_in_a_sweep_and_is_reported_per_suite(toy_task, tmp_path, monkeypatch):
    """The sweep records, trains, evaluates and tabulates a benchmark of the new env type with no code of
    its own: the env config comes from the task's fields, the suites and table columns from the task."""
    from primenet_test_utils import lerobot_script

    from lerobot_primenet.bench import run
    from lerobot_primenet.bench.report import aggregate
    from lerobot_primenet.bench.sweep import SweepConfig

    subprocess_run = run.subprocess.run

    def fast_train_here(command, **kwargs):  # the trainer's command line, run in this process
        if command[1:3] != ["-m", "lerobot_primenet.fast_train"]:
            return subprocess_run(command, **kwargs)
        lerobot_script(monkeypatch, "primenet-train-fast", command[3:])

    monkeypatch.setattr(run.subprocess, "run", fast_train_here)
    config = {
        "out": str(tmp_path / "sweep"),
        "seeds": [0],
        "steps": 200,
        "batch_size": 16,
        "eval_episodes": 2,
        "eval_batch_size": 2,
        "benchmarks": [
            {
                "name": "toy",
                "env": "toy_reach_test",
                "frames": 100,
                "episode_length": 10,
                "demonstrator": "script",
            }
        ],
        "methods": [{"name": "vanilla_bc", "policy_type": "bc"}],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    cfg = SweepConfig.load(path)
    bench = cfg.benchmark("toy")
    assert bench.recording_env_config(cfg.method("vanilla_bc")) == ToyReachEnv(episode_length=10)

    metrics = run.run_one(cfg, "toy", "vanilla_bc", 0)
    assert set(metrics["levels"]) == {"short", "long"}
    assert metrics["levels"]["short"]["toy_episodes"] == 2
    assert metrics["avg_return"] == np.mean([metrics["levels"][s]["avg_return"] for s in ("short", "long")])

    table = aggregate(cfg, path)
    assert set(table["toy"]["vanilla_bc"]) >= {"short/pc_success", "long/toy_episodes"}
    text = (tmp_path / "sweep/table.md").read_text()
    assert "2 episodes per start side" in text and "| long success % |" in text

    # the demonstrator on the runs' held-out episodes: its row and BC's share of it join the table
    from lerobot_primenet.bench import demonstrator

    record = demonstrator.main([f"--config={path}"])
    long = record["benchmarks"]["toy"]["suites"]["long"]
    assert record["benchmarks"]["toy"]["demonstrator"] == "script" and long["n_episodes"] == 2
    starts = [
        demonstrator.play(make_env(ToyReachEnv(episode_length=10)), lambda o, i, r: np.zeros(1), 100_000 + k)
        for k in range(2)
    ]
    assert long["pc_success"] == 100.0 and all(not p["is_success"] for p in starts)  # it is the expert acting
    aggregate(cfg, path)
    text = (tmp_path / "sweep/table.md").read_text()
    assert "| demonstrator (script) | " in text and "BC / demonstrator (success %" in text
