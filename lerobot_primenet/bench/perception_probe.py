"""How easy the copycat shortcut is relative to its cause, for an observation design: a perception probe.

    python eval/perception_probe.py --dataset_root=data/driving --repo_id=local/driving

On a driving recording (frames plus the privileged ``expert.state`` the recorder stores beside them) a
small CNN regressor is trained from the frame stack a policy sees (``history`` frames, channel-stacked)
and, separately, from the last frame alone, to predict at once:

* the ego speed and the previous action: what a history policy can read off the motion between frames,
  the copycat shortcut's inputs;
* the light state ahead and the gap to the car ahead: the causes of the expert's speed.

Each input's held-out R² per target is reported (episodes split, never frames, so held-out windows are
unseen routes), clipped at 0 (no better than predicting the held-out mean). The shortcut is easy where
speed and the previous action are predictable from the stack far beyond the single frame while the causes
are not; a camera-like frame should make the causes the harder part. The regressor is the policies'
own small CNN (:class:`~lerobot_primenet.common.backbones.ImageEncoder`) with a linear head, trained
with Adam on standardised targets.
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
from ..envs.urban_driving_spec import IMAGE_KEY, PRIVILEGED_FEATURES
from ..fast_data import InMemoryWindows
from ..tasks.urban_driving import EXPERT_STATE_KEY

# target name -> index into expert.state (None: the previous action, from the action column)
TARGETS = {
    "speed": PRIVILEGED_FEATURES.index("speed"),
    "previous_action": None,
    "light_state": PRIVILEGED_FEATURES.index("light_state"),
    "gap_ahead": PRIVILEGED_FEATURES.index("leader_gap"),
}
SHORTCUT_TARGETS = ("speed", "previous_action")


@dataclass
class ProbeConfig:
    """Which recording to probe, and how hard to train the regressor."""

    dataset_root: str = ""  # a driving recording (LeRobotDataset v3 with expert.state)
    repo_id: str = "local/driving"
    history: int = 7  # frames in the stack (the benchmark's n_obs_steps)
    held_out: float = 0.25  # share of episodes held out (the last ones)
    steps: int = 1500  # Adam steps per input
    batch_size: int = 64
    lr: float = 1e-3
    seed: int = 0
    # the CNN's convolution channels: the policies' image_encoder_channels for the frame probed
    encoder_channels: list[int] = field(default_factory=lambda: [32, 64, 64])
    results: str | None = None  # table folder; None = eval/results/perception_probe_<dataset folder>


def targets_of(windows: InMemoryWindows) -> dict[str, torch.Tensor]:
    """Per frame: each target's value and whether it exists (the first frame of an episode has no
    previous action)."""
    state, action = windows.columns[EXPERT_STATE_KEY], windows.columns["action"]
    episode = windows.columns["episode_index"].view(-1)
    first = torch.ones_like(episode, dtype=torch.bool)
    first[1:] = episode[1:] != episode[:-1]
    previous = torch.roll(action, 1, dims=0)
    values = {name: state[:, i : i + 1] if i is not None else previous for name, i in TARGETS.items()}
    return {**values, "valid": ~first}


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
    names = list(TARGETS)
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
    if EXPERT_STATE_KEY not in dataset.meta.features or IMAGE_KEY not in dataset.meta.features:
        raise ValueError(
            f"{cfg.dataset_root} needs {IMAGE_KEY!r} and {EXPERT_STATE_KEY!r}: record it in urban_driving."
        )
    fps = dataset.meta.fps
    windows = InMemoryWindows(dataset, {IMAGE_KEY: [i / fps for i in range(1 - cfg.history, 1)]})
    targets = targets_of(windows)
    episodes = windows.columns["episode_index"].view(-1)
    held = episodes >= np.quantile(episodes.unique().numpy(), 1 - cfg.held_out)
    valid = targets["valid"]
    train, test = torch.where(valid & ~held)[0], torch.where(valid & held)[0]
    if len(train) == 0 or len(test) == 0:
        raise ValueError(f"{cfg.dataset_root}: too few episodes to hold out {cfg.held_out:.0%} of them.")

    def stack(indices):  # (B, history * C, H, W): the frames a history policy sees, channel-stacked
        return windows.batch(indices)[IMAGE_KEY].flatten(1, 2)

    def last_frame(indices):
        return windows.batch(indices)[IMAGE_KEY][:, -1]

    return {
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
        raise ValueError("--dataset_root is required: a driving recording.")
    torch.set_num_threads(1)
    result = run_probe(cfg)
    names = list(TARGETS)
    lines = [
        f"Perception probe of `{cfg.dataset_root}`: held-out R² (clipped at 0) of a small-CNN regressor, "
        f"{result['train_windows']} training and {result['held_out_windows']} held-out windows "
        f"({cfg.held_out:.0%} of the episodes), {cfg.steps} Adam steps per input{_channels_note(cfg)}. Shortcut inputs: "
        f"{', '.join(SHORTCUT_TARGETS)}; causes: the rest.",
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
