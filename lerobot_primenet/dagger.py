"""DAgger (Ross, Gordon & Bagnell, AISTATS 2011): the online "upper bound" of the paper's table 2.

    python -m lerobot_primenet.dagger --dataset-root data/hopper --task Hopper-v5 --output-dir outputs/dagger

Rounds of: train the learner on the aggregated dataset; roll it out in the POMDP env; label every
visited state with the privileged expert (which sees the true state, ``info["true_observation"]``);
append those (POMDP observation, expert action) frames to the aggregated dataset. The budget is counted
in expert queries (the paper: 8k on MuJoCo), split evenly over the rounds; a final training pass
follows the last aggregation.

Choices the paper leaves open: the learner is any plugin policy type (default ``bc`` = BC-OH, the
architecture every method shares); it is warm-started from the previous round rather than retrained
from scratch (the same number of gradient steps per round either way); the learner's own action is
executed (beta = 0 after the expert-only initial dataset); normalisation statistics stay those of the
initial demonstrations. The aggregated dataset is a LeRobotDataset v3 copy under ``--output-dir``
(the input dataset is never modified), so ``lerobot-train`` can train on it too. The final policy is
saved with its processors under ``<output-dir>/pretrained_model`` for ``lerobot-eval --policy.path``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets import LeRobotDataset
from lerobot.envs.utils import preprocess_observation

from .common.cli import parse_dataclass
from .datasets.recording import RECORDING_INFO
from .envs import make_mujoco_pomdp_env
from .training import open_training_dataset, train_policy


@dataclass
class DAggerArgs:
    """Hyper-parameters of one DAgger run."""

    dataset_root: str = ""  # initial expert demonstrations (LeRobotDataset v3, recorded in the POMDP env)
    repo_id: str = "local/demonstrations"  # repo id of that dataset
    output_dir: str = ""  # new folder: aggregated dataset, final checkpoint, log
    task: str = "Hopper-v5"
    pomdp: str = "noisy_velocity"
    velocity_noise_std: float = 0.2
    episode_length: int | None = None  # None = the task's time limit
    expert: str = "shipped"  # "shipped" or the path stem of an exported expert
    policy_type: str = "bc"  # the learner
    policy_overrides: dict = field(default_factory=dict)  # e.g. {"n_obs_steps": 2}
    rounds: int = 4
    query_budget: int = 8000  # total expert labels over all rounds
    steps_per_round: int = 2000  # optimisation steps per training pass
    batch_size: int = 64
    seed: int = 0


def run_dagger(args: DAggerArgs, expert: Callable[[np.ndarray], np.ndarray] | None = None) -> dict:
    """Run DAgger; ``expert`` overrides ``args.expert`` (any callable true state -> action)."""
    from lerobot.policies import make_policy, make_policy_config, make_pre_post_processors

    from .experts.expert import Expert

    out = Path(args.output_dir)
    if out.exists():
        raise FileExistsError(f"{out} already exists; DAgger writes a new folder (nothing was overwritten).")
    if args.rounds < 1 or args.query_budget < args.rounds:
        raise ValueError("Need rounds >= 1 and query_budget >= rounds.")
    if expert is None:
        expert = Expert.shipped(args.task) if args.expert == "shipped" else Expert.load(args.expert)
    torch.manual_seed(args.seed)
    root = out / "dataset"
    shutil.copytree(args.dataset_root, root)
    initial = LeRobotDataset(args.repo_id, root=root)
    initial_frames, stats = initial.num_frames, initial.meta.stats

    config = make_policy_config(args.policy_type, device="cpu", push_to_hub=False, **args.policy_overrides)
    policy = make_policy(config, ds_meta=initial.meta)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=stats)
    env = make_mujoco_pomdp_env(
        args.task, args.pomdp, args.velocity_noise_std, episode_length=args.episode_length, render_mode=None
    )
    task_string = f"{args.task} ({args.pomdp})"
    log = {"args": asdict(args), "initial_frames": initial_frames, "rounds": []}
    optimizer, episode_seed = None, 100_000 + args.seed * 1000
    per_round = [
        args.query_budget // args.rounds + (r < args.query_budget % args.rounds) for r in range(args.rounds)
    ]
    for round_index, budget in enumerate(per_round):
        data = open_training_dataset(args.repo_id, root, config)
        optimizer = train_policy(
            policy,
            preprocessor,
            data,
            args.steps_per_round,
            args.batch_size,
            seed=args.seed + round_index,
            optimizer=optimizer,
        )
        writer = LeRobotDataset.resume(args.repo_id, root=root)
        queries, returns, episode_seed = collect(
            policy, preprocessor, postprocessor, env, expert, writer, budget, task_string, episode_seed
        )
        writer.finalize()
        log["rounds"].append(
            {
                "round": round_index,
                "queries": queries,
                "learner_returns": returns,
                "dataset_frames": LeRobotDataset(args.repo_id, root=root).num_frames,
            }
        )
        print(json.dumps(log["rounds"][-1]))
    data = open_training_dataset(args.repo_id, root, config)
    train_policy(
        policy,
        preprocessor,
        data,
        args.steps_per_round,
        args.batch_size,
        seed=args.seed + args.rounds,
        optimizer=optimizer,
    )
    checkpoint = out / "pretrained_model"
    policy.save_pretrained(checkpoint)
    preprocessor.save_pretrained(checkpoint)
    postprocessor.save_pretrained(checkpoint)
    log["total_queries"] = sum(r["queries"] for r in log["rounds"])
    recording = root / RECORDING_INFO
    info = json.loads(recording.read_text()) if recording.exists() else {}
    recording.write_text(json.dumps({**info, "dagger_queries": log["total_queries"]}, indent=2))
    log["final_frames"] = LeRobotDataset(args.repo_id, root=root).num_frames
    (out / "dagger_log.json").write_text(json.dumps(log, indent=2))
    env.close()
    return log


@torch.no_grad()
def collect(
    policy, preprocessor, postprocessor, env, expert, writer, budget: int, task: str, episode_seed: int
):
    """Roll out the learner for ``budget`` steps; label each visited state with the expert."""
    queries, returns = 0, []
    while queries < budget:
        obs, info = env.reset(seed=episode_seed)
        episode_seed += 1
        policy.reset()
        done, total = False, 0.0
        while not done and queries < budget:
            label = np.asarray(expert(info["true_observation"]), dtype=np.float32)
            queries += 1
            writer.add_frame({"observation.state": obs["agent_pos"], "action": label, "task": task})
            batch = preprocessor(preprocess_observation({"agent_pos": obs["agent_pos"][None]}))
            action = postprocessor(policy.select_action(batch))[0].numpy()
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = terminated or truncated
        writer.save_episode()
        returns.append(round(total, 1))
    return queries, returns, episode_seed


def parse_args(argv: list[str] | None = None) -> DAggerArgs:
    return parse_dataclass(DAggerArgs, __doc__, argv, required=("dataset_root", "output_dir"))


if __name__ == "__main__":
    run_dagger(parse_args())
