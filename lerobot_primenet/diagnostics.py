"""Copycat diagnostics for any LeRobot policy checkpoint on any LeRobot dataset.

    primenet-diagnose --policy_path=outputs/run/checkpoints/last/pretrained_model \\
        --dataset_root=data/hopper --repo_id=local/hopper [--samples=2000] [--out=diagnostics.json]

Three measurements (PrimeNet paper, appendix F; FCA; PALR):

* **do(x)** -- replace the observation history by copies of the current frame (a counterfactual
  stationary history, "previous action = 0") and measure how much the action changes. It runs through
  the policy's own inference path (preprocessor + ``reset`` + ``select_action``, one frame at a time),
  so it works for any policy that keeps its own history (``n_action_steps`` is forced to 1 where the
  config has it, so every call re-plans). Reported: mean |change| per action dimension divided by the
  dataset's action std (0 = the policy ignores the past). With ``--accel_index`` and ``--speed_key``
  (driving) also the paper's metric: the fraction of moving (speed > 0) and accelerating (accel > 0)
  samples whose action turns to stop/brake (accel <= 0) under do(x) (paper: 66% vanilla BC, 28% PrimeNet).
* **do(zeta)** (PrimeNet with ``zeta_source=output``) -- replace each sample's priming variable by another
  sample's and report |change of the final action| / |change of zeta|: how strongly f follows its prime
  (1 for residual priming whose correction ignores zeta; 0 for an f that ignores it).
* **previous-action probe** -- ridge regression from the policy's history embedding to a_{t-1}, R^2 on
  held-out samples (what FCA and PALR try to remove), beside the R^2 of a_{t-1} from a_t alone. The
  embedding is the output of ``policy.history_embedding_module()`` for the plugin's policies, or of
  ``--embedding_module=<name>`` (any submodule) for others. With ``--speed_key`` (driving) also the R^2 of
  the ego speed from the same embedding: how much of the motion cue the copycat reads the history carries.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import draccus
import torch
from lerobot.datasets import LeRobotDataset
from torch import Tensor

from .fast_data import InMemoryWindows

# Bumped whenever run_diagnostics reports a new measurement, so saved reports made before it are redone
# where their checkpoint is still at hand (2: the speed probe).
DIAGNOSTICS_VERSION = 2


def observation_keys(policy) -> list[str]:
    features = policy.config.input_features or {}
    return [key for key in features if key.startswith("observation.")]


@functools.lru_cache(maxsize=2)
def _windows(dataset: LeRobotDataset, deltas: tuple) -> InMemoryWindows:
    """The dataset in memory for these deltas, shared by every checkpoint diagnosed on it: a benchmark's
    policies share their history length, so its frames are decoded once, not once per checkpoint."""
    return InMemoryWindows(dataset, {key: list(values) for key, values in deltas})


def sample_windows(dataset: LeRobotDataset, policy, samples: int, seed: int) -> dict:
    """Raw (unnormalised) history windows of length n_obs_steps and (a_{t-1}, a_t) for random samples that
    have a full history inside their episode."""
    n_obs = max(1, int(getattr(policy.config, "n_obs_steps", 1) or 1))
    fps = dataset.meta.fps
    deltas = {key: [i / fps for i in range(1 - n_obs, 1)] for key in observation_keys(policy)}
    deltas["action"] = [-1 / fps, 0.0]
    windows = _windows(dataset, tuple((key, tuple(values)) for key, values in deltas.items()))
    frame_index = windows.columns["frame_index"].long()
    eligible = torch.nonzero(frame_index >= n_obs).flatten()  # no padded frame, and a real a_{t-1}
    generator = torch.Generator().manual_seed(seed)
    chosen = eligible[torch.randperm(len(eligible), generator=generator)[:samples]]
    return windows.batch(chosen)


@torch.no_grad()
def actions_after_history(policy, preprocessor, postprocessor, frames: list[dict]) -> Tensor:
    """Reset the policy, feed it ``frames`` (each a batch of one frame per sample) in order, return the
    unnormalised action after the last one."""
    policy.reset()
    action = None
    for frame in frames:
        action = policy.select_action(preprocessor(dict(frame)))
    return postprocessor(action)


def do_x(policy, preprocessor, postprocessor, windows: dict, seed: int = 0) -> tuple[Tensor, Tensor]:
    """Actions for the real history and for the stationary history (current frame repeated).

    Both passes draw the same random numbers, so a sampling policy (Diffusion's denoising noise) differs
    between them only by the history, not by its noise; the caller's random state is left as it was."""
    keys = observation_keys(policy)
    n_obs = windows[keys[0]].shape[1]
    real = [{key: windows[key][:, t] for key in keys} for t in range(n_obs)]
    stationary = [{key: windows[key][:, -1] for key in keys} for _ in range(n_obs)]
    actions = []
    with torch.random.fork_rng():
        for frames in (real, stationary):
            torch.manual_seed(seed)
            actions.append(actions_after_history(policy, preprocessor, postprocessor, frames))
    return actions[0], actions[1]


def ridge_r2(features: Tensor, target: Tensor, seed: int, ridge: float = 1e-3) -> float:
    """R^2 on a held-out 20% of a ridge regression (features standardised, bias included)."""
    n = features.shape[0]
    order = torch.randperm(n, generator=torch.Generator().manual_seed(seed))
    train, test = order[: int(0.8 * n)], order[int(0.8 * n) :]
    mean, std = features[train].mean(0), features[train].std(0) + 1e-6
    x = torch.cat([(features - mean) / std, torch.ones(n, 1)], dim=1).double()
    y = target.double()
    a = x[train].T @ x[train] + ridge * len(train) * torch.eye(x.shape[1], dtype=torch.float64)
    weights = torch.linalg.solve(a, x[train].T @ y[train])
    residual = ((x[test] @ weights - y[test]) ** 2).sum()
    total = ((y[test] - y[train].mean(0)) ** 2).sum()
    return float(1 - residual / total)


@torch.no_grad()
def capture_embedding(policy, preprocessor, module, windows: dict) -> Tensor:
    """Output of ``module`` when the policy acts after the real history of each sample."""
    captured = []
    handle = module.register_forward_hook(
        lambda m, i, o: captured.append(o[0] if isinstance(o, tuple) else o)
    )
    keys = observation_keys(policy)
    try:
        policy.reset()
        for t in range(windows[keys[0]].shape[1]):
            captured.clear()
            policy.select_action(preprocessor({key: windows[key][:, t] for key in keys}))
    finally:
        handle.remove()
    return captured[-1].flatten(1).float()


@torch.no_grad()
def do_zeta_effect(policy, preprocessor, windows: dict, seed: int) -> float | None:
    """PrimeNet with an action-valued prime (``zeta_source="output"``) only:
    |a(x, zeta') - a(x, zeta)| / |zeta' - zeta|, with zeta' another sample's prime and a the final action
    (every variant's: through the activation, and for residual priming zeta' + f(x, zeta'))."""
    model = getattr(policy, "model", None)
    if policy.config.type != "primenet" or policy.config.zeta_source != "output":
        return None
    keys = list(policy.config.observation_features)
    # Windows through the preprocessor: normalised, with k(x) added by its key-input step.
    history, key = policy.split_batch(preprocessor({k: windows[k] for k in keys}))
    action, _, zeta = model(history, key)
    permutation = torch.randperm(zeta.shape[0], generator=torch.Generator().manual_seed(seed))
    swapped = model.final_action(history, key, zeta[permutation])
    return float((swapped - action).norm(dim=-1).mean() / (zeta[permutation] - zeta).norm(dim=-1).mean())


def run_diagnostics(
    policy,
    preprocessor,
    postprocessor,
    dataset: LeRobotDataset,
    samples: int = 2000,
    seed: int = 0,
    embedding_module: str | None = None,
    accel_index: int | None = None,
    speed_key: str | None = None,
) -> dict:
    if hasattr(policy.config, "n_action_steps"):
        policy.config.n_action_steps = 1
    policy.eval()
    windows = sample_windows(dataset, policy, samples, seed)
    real, stationary = do_x(policy, preprocessor, postprocessor, windows, seed)
    action_std = windows["action"][:, -1].std(0) + 1e-8
    report = {
        "samples": int(real.shape[0]),
        "dox_action_change": float(((real - stationary).abs() / action_std).mean()),
        "dox_action_change_per_dim": ((real - stationary).abs() / action_std).mean(0).tolist(),
    }
    speed = None
    if speed_key is not None:
        speed = windows[speed_key]
        speed = speed[:, -1] if speed_key.startswith("observation.") else speed  # current frame of a window
        speed = speed.reshape(len(speed), -1)[:, 0].float()
    if accel_index is not None and speed is not None:
        moving = (speed > 0) & (real[:, accel_index] > 0)
        flips = moving & (stationary[:, accel_index] <= 0)
        report["dox_flip_to_brake_fraction"] = float(flips.sum() / moving.sum().clamp(min=1))
        report["dox_moving_accelerating_samples"] = int(moving.sum())
    module = policy.get_submodule(embedding_module) if embedding_module else None
    if module is None and hasattr(policy, "history_embedding_module"):
        module = policy.history_embedding_module()
    previous, current = windows["action"][:, 0], windows["action"][:, 1]
    report["probe_r2_prev_action_from_current_action"] = ridge_r2(current, previous, seed)
    if module is not None:
        embedding = capture_embedding(policy, preprocessor, module, windows)
        report["probe_r2_prev_action_from_embedding"] = ridge_r2(embedding, previous, seed)
        report["probe_r2_prev_action_from_embedding_and_current_action"] = ridge_r2(
            torch.cat([embedding, current], dim=1), previous, seed
        )
        if speed is not None:
            report["probe_r2_speed_from_embedding"] = ridge_r2(embedding, speed[:, None], seed)
    zeta_effect = do_zeta_effect(policy, preprocessor, windows, seed)
    if zeta_effect is not None:
        report["dozeta_effect"] = zeta_effect
    return report


def load_checkpoint(path: str | Path, overrides: dict | None = None):
    """Policy + processors of any LeRobot checkpoint (plugin policies are registered by the import);
    ``overrides`` change config fields as ``--policy.<field>=<value>`` would (e.g. ``{"inference":
    "priming"}``), checked by the config class."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies import get_policy_class, make_pre_post_processors

    import lerobot_primenet  # noqa: F401

    flags = [f"--{k}={v if isinstance(v, str) else json.dumps(v)}" for k, v in (overrides or {}).items()]
    config = PreTrainedConfig.from_pretrained(path, cli_overrides=flags)
    config.device = "cpu"
    policy = get_policy_class(config.type).from_pretrained(path, config=config)
    preprocessor, postprocessor = make_pre_post_processors(
        config, pretrained_path=str(path), preprocessor_overrides={"device_processor": {"device": "cpu"}}
    )
    return policy, preprocessor, postprocessor


@dataclass
class DiagnoseConfig:
    """Which checkpoint to diagnose on which demonstrations."""

    policy_path: str = ""  # a pretrained_model folder
    dataset_root: str = ""  # the demonstrations it was trained on (LeRobotDataset v3)
    repo_id: str = "local/dataset"
    samples: int = 2000  # history windows drawn from the dataset
    seed: int = 0
    embedding_module: str | None = None  # submodule whose output is the history embedding
    accel_index: int | None = None  # action dimension of acceleration (driving)
    speed_key: str | None = None  # dataset column with the ego speed (driving)
    out: str | None = None  # write the report as JSON here


def diagnose(cfg: DiagnoseConfig) -> dict:
    """The report of :func:`run_diagnostics` on ``cfg``'s checkpoint and dataset."""
    if not cfg.policy_path or not cfg.dataset_root:
        raise ValueError("--policy_path and --dataset_root are required.")
    policy, preprocessor, postprocessor = load_checkpoint(cfg.policy_path)
    dataset = LeRobotDataset(cfg.repo_id, root=cfg.dataset_root)
    report = run_diagnostics(
        policy,
        preprocessor,
        postprocessor,
        dataset,
        cfg.samples,
        cfg.seed,
        cfg.embedding_module,
        cfg.accel_index,
        cfg.speed_key,
    )
    return {"policy_path": str(cfg.policy_path), "policy_type": policy.config.type, **report}


def main(argv: list[str] | None = None) -> None:
    cfg = draccus.parse(DiagnoseConfig, args=argv)
    text = json.dumps(diagnose(cfg), indent=2)
    if cfg.out:
        Path(cfg.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
