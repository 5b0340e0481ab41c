"""How easy the copycat shortcut is relative to its cause, for an observation design: a perception probe.

    python eval/perception_probe.py --dataset_root=data/driving --repo_id=local/driving

On a recording with privileged labels (frames plus the ``expert.state`` the recorder stores beside them:
``urban_driving``, ``metaworld_small``) a small CNN regressor is trained from the frame stack a policy sees
(``history`` frames, channel-stacked) and, separately, from the last frame alone, to predict at once:

* the previous action and the env type's motion targets (driving: the ego speed; MetaWorld: the hand's
  velocity): what a history policy can read off the motion between frames, the copycat shortcut's inputs;
* the env type's causes of the expert's action (driving: the light state ahead and the gap to the car
  ahead; MetaWorld: the object's and the goal's positions).

The targets are the env type's :meth:`~lerobot_primenet.tasks.Task.probe_targets`. Each input's held-out
R² per target is reported (episodes split, never frames, so held-out windows are unseen episodes), clipped
at 0 (no better than predicting the held-out mean). The shortcut is easy where the motion targets are
predictable from the stack far beyond the single frame while the causes are not; a frame that hides a cause
(too small to show the goal, say) shows as a cause near 0 from either input. The regressor is the policies'
own small CNN (:class:`~lerobot_primenet.common.backbones.ImageEncoder`) with a linear head, trained with
Adam on standardised targets.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import draccus
import numpy as np
import pandas as pd
import torch
from lerobot.datasets import LeRobotDataset
from torch import nn
from tqdm import trange

from ..common.backbones import ImageEncoder
from ..common.provenance import write_stamped_result
from ..common.tables import markdown_lines
from ..datasets.recording import read_recording_info
from ..fast_data import InMemoryWindows
from ..tasks import Task, get_task
from ..tasks.urban_driving import EXPERT_STATE_KEY

PREVIOUS_ACTION = "previous_action"  # a target of every env type: the action column one frame back


@dataclass
class ProbeConfig:
    """Which recording to probe, and how hard to train the regressor."""

    dataset_root: str = ""  # a recording with expert.state (LeRobotDataset v3)
    repo_id: str = "local/driving"
    # the env type whose probe targets are predicted; None = the recording's (meta/primenet_recording.json)
    env_type: str | None = None
    history: int = 7  # frames in the stack (the benchmark's n_obs_steps)
    held_out: float = 0.25  # share of episodes held out (the last ones)
    steps: int = 1500  # Adam steps per input
    batch_size: int = 64
    lr: float = 1e-3
    seed: int = 0
    # the CNN's convolution channels: the policies' image_encoder_channels for the frame probed
    encoder_channels: list[int] = field(default_factory=lambda: [32, 64, 64])
    results: str | None = None  # table folder; None = eval/results/perception_probe_<dataset folder>


def shortcut_names(task: Task) -> tuple[str, ...]:
    """The probe's shortcut targets of an env type: its motion targets and the previous action."""
    return (*task.probe_shortcuts, PREVIOUS_ACTION)


def targets_of(windows: InMemoryWindows, task: Task) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
    """Per frame, each target's value (shortcuts first), and whether every target exists there (the first
    frame of an episode has no previous action)."""
    state, action = windows.columns[EXPERT_STATE_KEY], windows.columns["action"]
    episode = windows.columns["episode_index"].view(-1)
    first = torch.ones_like(episode, dtype=torch.bool)
    first[1:] = episode[1:] != episode[:-1]
    task_targets = task.probe_targets(state)
    values = {PREVIOUS_ACTION: torch.roll(action, 1, dims=0), **task_targets}
    order = [*shortcut_names(task), *(n for n in task_targets if n not in task.probe_shortcuts)]
    return {name: values[name] for name in order}, ~first


def image_key_of(dataset: LeRobotDataset) -> str:
    """The recording's one camera feature."""
    keys = [k for k, f in dataset.meta.features.items() if f["dtype"] in ("image", "video")]
    if len(keys) != 1:
        raise ValueError(f"The perception probe reads one camera feature; {dataset.root} has {keys}.")
    return keys[0]


def r2(predicted: torch.Tensor, actual: torch.Tensor) -> float:
    """Coefficient of determination over all dimensions, clipped to [0, 1]."""
    residual = ((predicted - actual) ** 2).sum()
    total = ((actual - actual.mean(0)) ** 2).sum()
    if total <= 0:
        return 0.0
    return float(min(1.0, max(0.0, 1.0 - residual / total)))


def probe_input(
    frames, targets: dict[str, torch.Tensor], train: torch.Tensor, test: torch.Tensor, cfg
) -> dict:
    """Held-out R² per target of a CNN regressor trained at ``train`` on ``frames(indices)`` (B, C, H, W)."""
    torch.manual_seed(cfg.seed)
    names = list(targets)
    y = torch.cat([targets[n] for n in names], dim=1).float()
    widths = [targets[n].shape[1] for n in names]
    mean, std = y[train].mean(0), y[train].std(0).clamp_min(1e-6)
    y = (y - mean) / std
    _, channels, height, width = frames(train[:1]).shape
    model = nn.Sequential(
        ImageEncoder(channels, height, width, tuple(cfg.encoder_channels), 256), nn.Linear(256, y.shape[1])
    )
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    generator = torch.Generator().manual_seed(cfg.seed)
    for _ in trange(cfg.steps, desc=f"probe ({channels} channels)", mininterval=5, leave=False):
        batch = train[torch.randint(len(train), (cfg.batch_size,), generator=generator)]
        loss = nn.functional.mse_loss(model(frames(batch)), y[batch])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        predicted = torch.cat([model(frames(chunk)) for chunk in test.split(256)])
    columns = torch.split(torch.arange(y.shape[1]), widths)
    return {name: r2(predicted[:, c], y[test][:, c]) for name, c in zip(names, columns, strict=True)}


def run_probe(cfg: ProbeConfig) -> dict:
    """R² per input (``stack``, ``single_frame``) and target on the held-out episodes of the recording."""
    dataset = LeRobotDataset(cfg.repo_id, root=cfg.dataset_root)
    if EXPERT_STATE_KEY not in dataset.meta.features:
        raise ValueError(
            f"{cfg.dataset_root} has no {EXPERT_STATE_KEY!r} to probe for: record it with the plugin's "
            "recorder in an env type that stores it (urban_driving, metaworld_small)."
        )
    image_key = image_key_of(dataset)
    task = get_task(cfg.env_type or read_recording_info(cfg.dataset_root)["env_type"])
    fps = dataset.meta.fps
    windows = InMemoryWindows(dataset, {image_key: [i / fps for i in range(1 - cfg.history, 1)]})
    targets, valid = targets_of(windows, task)
    episodes = windows.columns["episode_index"].view(-1)
    held = episodes >= np.quantile(episodes.unique().numpy(), 1 - cfg.held_out)
    train, test = torch.where(valid & ~held)[0], torch.where(valid & held)[0]
    if len(train) == 0 or len(test) == 0:
        raise ValueError(f"{cfg.dataset_root}: too few episodes to hold out {cfg.held_out:.0%} of them.")

    def stack(indices):  # (B, history * C, H, W): the frames a history policy sees, channel-stacked
        return windows.batch(indices)[image_key].flatten(1, 2)

    def last_frame(indices):
        return windows.batch(indices)[image_key][:, -1]

    return {
        "env_type": task.env_type,
        "shortcuts": list(shortcut_names(task)),
        "frames": len(episodes),
        "train_windows": len(train),
        "held_out_windows": len(test),
        "r2": {
            "stack": probe_input(stack, targets, train, test, cfg),
            "single_frame": probe_input(last_frame, targets, train, test, cfg),
        },
    }


def _channels_note(cfg: ProbeConfig) -> str:
    default = ProbeConfig().encoder_channels
    return "" if cfg.encoder_channels == default else f", CNN channels {cfg.encoder_channels}"


def main(argv: list[str] | None = None) -> str:
    cfg = draccus.parse(ProbeConfig, args=argv)
    if not cfg.dataset_root:
        raise ValueError("--dataset_root is required: a recording with expert.state.")
    torch.set_num_threads(1)
    result = run_probe(cfg)
    names = list(result["r2"]["stack"])
    lines = [
        f"Perception probe of `{cfg.dataset_root}`: held-out R² (clipped at 0) of a small-CNN regressor, "
        f"{result['train_windows']} training and {result['held_out_windows']} held-out windows "
        f"({cfg.held_out:.0%} of the episodes), {cfg.steps} Adam steps per input{_channels_note(cfg)}. Shortcut inputs: "
        f"{', '.join(result['shortcuts'])}; causes: the rest.",
        "",
    ]
    rows = [
        [
            f"{cfg.history}-frame stack" if name == "stack" else "last frame",
            *(f"{scores[n]:.2f}" for n in names),
        ]
        for name, scores in result["r2"].items()
    ]
    lines += markdown_lines(pd.DataFrame(rows, columns=["input", *names]))
    folder = cfg.results or f"eval/results/perception_probe_{Path(cfg.dataset_root).name}"
    return write_stamped_result(
        Path(folder), "python eval/perception_probe.py", argv, {**result, "config": asdict(cfg)}, lines
    )


if __name__ == "__main__":
    main()
