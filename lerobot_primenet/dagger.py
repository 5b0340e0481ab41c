"""DAgger (Ross, Gordon & Bagnell, AISTATS 2011): the online "upper bound" of the paper's table 2.

    primenet-dagger --dataset_root=data/hopper --output_dir=outputs/dagger \
        --env.type=mujoco_pomdp --env.task=Hopper-v5 --env.pomdp=noisy_velocity
    primenet-dagger --dataset_root=data/driving --output_dir=outputs/dagger_driving \
        --env.type=urban_driving --env.traffic=mixed

(``python -m lerobot_primenet.dagger`` is the same command; ``--config_path`` reads the fields from a file.)

Rounds of: train the learner on the aggregated dataset; roll it out in the env; label every visited
state with the privileged expert (which sees the true state, ``info["true_observation"]``: the shipped
MuJoCo expert, or on ``urban_driving`` the rule-based driver that recorded the demonstrations); append
those (observation as the policy sees it, expert action) frames to the aggregated dataset, in exactly
the layout the recorder writes (the env type's :meth:`lerobot_primenet.tasks.Task.recording`). The budget
is counted in expert queries (the paper: 8k on MuJoCo), split evenly over the rounds; a final training
pass follows the last aggregation.

Choices the paper leaves open: the learner is any plugin policy type (default ``bc`` = BC-OH, the
architecture every method shares); it is warm-started from the previous round rather than retrained
from scratch; the learner's own action is executed (beta = 0 after the expert-only initial dataset);
normalisation statistics stay those of the initial demonstrations; driving rollouts draw their traffic
level per route (``--env.traffic=mixed``, as the demonstrations did). The learner acts through the same
observation pipeline as ``lerobot-eval`` (``preprocess_observation``, the env processor, the policy's
processors). The aggregated dataset is a LeRobotDataset v3 copy under ``--output_dir`` (the input
dataset is never modified), so ``lerobot-train`` can train on it too. The final policy is saved with
its processors under ``<output_dir>/pretrained_model`` for ``lerobot-eval --policy.path``.

Training budget and protocol: the offline methods train ``epochs * ceil(frames / batch_size)`` steps.
With ``--epochs_per_pass=E`` each of DAgger's ``rounds + 1`` passes trains ``E * ceil(frames /
batch_size)`` steps on the aggregate it sees (``E = epochs / (rounds + 1)`` makes DAgger's epochs add up
to the offline methods'); with ``E = 0`` each pass trains ``--steps_per_round`` steps. Every pass trains
as :mod:`lerobot_primenet.fast_train` does (the policy's optimizer and scheduler presets, the preset's
gradient clipping, epoch-wise batches: :func:`lerobot_primenet.training.train_policy`), from the
previous pass's weights with a fresh optimizer and scheduler, so a decaying learning rate restarts at
every pass. ``dagger_log.json`` records each pass's frames and steps (``passes``).

Rollout seeds: episode ``e`` (counted over all rounds) of run seed ``s`` resets with
:func:`rollout_seed` ``= 10_000_000 + 100_000 * s + e``, so expert labels never come from an evaluation
episode's initial state or noise stream. Evaluation resets with ``100_000 + 1000 * s + i``
(``bench.run.run_one``; LeRobot's ``eval_policy`` seeds ``start_seed + i``) and recordings with
``0..N``: both stay below 10,000,000 for run seeds below 9,900 and up to 1000 evaluation episodes. A
run's rollouts stay inside its own block of 100,000 seeds: a run that would need more episodes stops with
an error (the budget counts queries, and an episode is as many queries as it has steps, so a budget above
100,000 queries fits in the block unless its episodes are very short).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import numpy as np
import torch
from lerobot.datasets import LeRobotDataset
from lerobot.envs import EnvConfig, make_env_pre_post_processors
from lerobot.envs.utils import preprocess_observation
from lerobot.utils.constants import ACTION

from .datasets.recording import RECORDING_INFO, appending_to, checked_frame
from .envs import MujocoPOMDPEnv
from .tasks import RecordingEnv, get_task
from .training import open_training_dataset, steps_for_epochs, train_policy

# Learner rollout seeds: ROLLOUT_SEED_BASE + ROLLOUT_SEED_STRIDE * run seed + episode index. The base lies
# above every evaluation seed (100_000 + 1000 * seed + i) and recording seed (0..N) the benchmarks use.
ROLLOUT_SEED_BASE = 10_000_000
ROLLOUT_SEED_STRIDE = 100_000


def rollout_seed(run_seed: int, episode: int) -> int:
    """The reset seed of the learner's ``episode``-th rollout (counted over all rounds) in run ``run_seed``:
    disjoint from the evaluation episodes' seeds, so no expert label is collected from an evaluation
    episode's initial state (or noise stream, seeded ``seed + 1``)."""
    if not 0 <= episode < ROLLOUT_SEED_STRIDE:
        raise ValueError(f"Rollout episode {episode} is outside 0..{ROLLOUT_SEED_STRIDE - 1}.")
    if run_seed < 0:
        raise ValueError(f"Run seed must be >= 0, got {run_seed}.")
    return ROLLOUT_SEED_BASE + ROLLOUT_SEED_STRIDE * run_seed + episode


@dataclass
class DAggerArgs:
    """Hyper-parameters of one DAgger run."""

    dataset_root: str = ""  # initial expert demonstrations (LeRobotDataset v3, recorded in the POMDP env)
    repo_id: str = "local/demonstrations"  # repo id of that dataset
    output_dir: str = ""  # new folder: aggregated dataset, final checkpoint, log
    # the env the learner is rolled out in, as the demonstrations were recorded (--env.type=mujoco_pomdp
    # --env.task=Hopper-v5 ..., or --env.type=urban_driving --env.traffic=mixed)
    env: EnvConfig = field(default_factory=lambda: MujocoPOMDPEnv(task="Hopper-v5", pomdp="noisy_velocity"))
    # the privileged expert that labels visited states: "shipped" (the env type's: MuJoCo the task's
    # expert, driving the rule-based driver), "shipped:<name>" (a shipped expert by name, e.g.
    # shipped:Hopper-v5-ppo) or the path stem of an exported expert
    expert: str = "shipped"
    policy_type: str = "bc"  # the learner
    policy_overrides: dict = field(default_factory=dict)  # e.g. {"n_obs_steps": 2}
    rounds: int = 4
    query_budget: int = 8000  # total expert labels over all rounds
    steps_per_round: int = 2000  # optimisation steps per training pass (when epochs_per_pass = 0)
    # > 0: each pass trains epochs_per_pass * ceil(aggregate frames / batch_size) steps instead
    epochs_per_pass: int = 0
    batch_size: int = 64
    seed: int = 0


def pass_steps(args: DAggerArgs, frames: int) -> int:
    """Gradient steps of one training pass over an aggregate of ``frames`` frames."""
    if args.epochs_per_pass > 0:
        return steps_for_epochs(args.epochs_per_pass, frames, args.batch_size)
    return args.steps_per_round


def run_dagger(args: DAggerArgs, expert: Callable[[np.ndarray], np.ndarray] | None = None) -> dict:
    """Run DAgger; ``expert`` overrides ``args.expert`` (any callable true state -> action)."""
    from lerobot.policies import make_policy, make_policy_config, make_pre_post_processors

    if not args.dataset_root or not args.output_dir:
        raise ValueError("--dataset_root (the demonstrations) and --output_dir (a new folder) are required.")
    out = Path(args.output_dir)
    if out.exists():
        raise FileExistsError(f"{out} already exists; DAgger writes a new folder (nothing was overwritten).")
    check_budget(args)
    env_cfg = args.env
    if expert is None:
        expert = get_task(env_cfg).expert(env_cfg, args.expert)
    torch.manual_seed(args.seed)
    root = out / "dataset"
    shutil.copytree(args.dataset_root, root)
    initial = LeRobotDataset(args.repo_id, root=root)
    initial_frames, stats = initial.num_frames, initial.meta.stats

    config = make_policy_config(args.policy_type, device="cpu", push_to_hub=False, **args.policy_overrides)
    policy = make_policy(config, ds_meta=initial.meta)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=stats)
    processors = (
        *make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=config),
        preprocessor,
        postprocessor,
    )
    rec = get_task(env_cfg).recording(env_cfg)
    log = {"args": draccus.encode(args), "initial_frames": initial_frames, "rounds": [], "passes": []}
    episode = 0
    per_round = [
        args.query_budget // args.rounds + (r < args.query_budget % args.rounds) for r in range(args.rounds)
    ]

    def training_pass(index: int) -> None:
        data = open_training_dataset(args.repo_id, root, config)
        steps = pass_steps(args, data.num_frames)
        result = train_policy(policy, preprocessor, data, steps, args.batch_size, seed=args.seed + index)
        log["passes"].append({"pass": index, **result})
        print(json.dumps(log["passes"][-1]))

    for round_index, budget in enumerate(per_round):
        training_pass(round_index)
        first = episode
        with appending_to(args.repo_id, root) as writer:
            queries, returns, episode = collect(
                policy, processors, rec, expert, writer, budget, args.seed, first
            )
        log["rounds"].append(
            {
                "round": round_index,
                "queries": queries,
                "learner_returns": returns,
                # first and last reset seed of the round
                "episode_seeds": [rollout_seed(args.seed, first), rollout_seed(args.seed, episode - 1)],
                "dataset_frames": LeRobotDataset(args.repo_id, root=root).num_frames,
            }
        )
        print(json.dumps(log["rounds"][-1]))
    training_pass(args.rounds)
    log["total_steps"] = sum(p["steps"] for p in log["passes"])
    log["total_epochs"] = sum(p["epochs"] for p in log["passes"])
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
    rec.env.close()
    return log


def check_budget(args: DAggerArgs) -> None:
    """Refuse rounds, queries or training passes that cannot run, naming the setting."""
    if args.rounds < 1 or args.query_budget < args.rounds:
        raise ValueError(
            f"Need rounds >= 1 and query_budget >= rounds, got {args.rounds} and {args.query_budget}."
        )
    if args.epochs_per_pass < 0 or (args.epochs_per_pass == 0 and args.steps_per_round < 0):
        raise ValueError("Need epochs_per_pass >= 0, and steps_per_round >= 0 when epochs_per_pass is 0.")


@torch.no_grad()
def collect(policy, processors, rec: RecordingEnv, expert, writer, budget: int, run_seed: int, episode: int):
    """Roll out the learner for ``budget`` steps from rollout ``episode`` of run ``run_seed`` on (reset
    seeds: :func:`rollout_seed`); label each visited state with the expert. Returns the queries, the
    episodes' returns and the index of the next episode.

    ``processors`` = (env pre, env post, policy pre, policy post), applied as ``lerobot-eval`` does.
    """
    env_preprocessor, env_postprocessor, preprocessor, postprocessor = processors
    queries, returns = 0, []
    while queries < budget:
        obs, info = rec.env.reset(seed=rollout_seed(run_seed, episode))
        episode += 1
        policy.reset()
        done, total, step = False, 0.0, 0
        while not done and queries < budget:
            label = np.asarray(expert(info["true_observation"]), dtype=np.float32)
            queries += 1
            frame = {**rec.to_frame(obs, info), "action": label, "task": rec.task}
            writer.add_frame(checked_frame(frame, writer.meta.total_episodes, step))
            step += 1
            batch = env_preprocessor({**preprocess_observation(_batched(obs)), "task": [rec.task]})
            action = postprocessor(policy.select_action(preprocessor(batch)))
            action = env_postprocessor({ACTION: action})[ACTION][0].numpy()
            obs, reward, terminated, truncated, info = rec.env.step(action)
            total += float(reward)
            done = terminated or truncated
        writer.save_episode()
        returns.append(round(total, 1))
    return queries, returns, episode


def _batched(obs):
    """One env's observation as a batch of one (what a vector env returns), nested dicts included."""
    if isinstance(obs, dict):
        return {key: _batched(value) for key, value in obs.items()}
    return np.asarray(obs)[None]


def main(argv: list[str] | None = None) -> None:
    run_dagger(draccus.parse(DAggerArgs, args=argv))


if __name__ == "__main__":
    main()
