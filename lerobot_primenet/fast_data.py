"""A fast in-memory training path for benchmarks, with exactly LeRobotDataset's window semantics.

``lerobot-train``'s loader builds every history window sample by sample (~5 ms each here). For the small
state/image datasets of the benchmarks the whole dataset fits in memory, so :class:`InMemoryWindows`
loads it once into tensors and gathers windows for a whole batch with one indexing operation:

* the frames of ``delta_timestamps`` (``round(delta * fps)`` frames from the sample), clamped to the
  sample's episode -- copies of the first frame before an episode starts, of the last after it ends;
* ``<key>_is_pad`` flags exactly where LeRobotDataset sets them;
* images as float32 in [0, 1], channel first (LeRobot's ``ToTensor`` conversion).

:class:`EpochSampler` draws the batch indices: each epoch a new permutation of every frame, as
``lerobot-train``'s shuffling loader does. ``tests/test_fast_data.py`` checks that its batches equal
LeRobotDataset's for the same indices. Video
datasets are not supported here (they need per-frame decoding): use ``lerobot-train`` for those.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch
from lerobot.datasets import LeRobotDataset
from torch import Tensor

INDEX_KEYS = ("timestamp", "frame_index", "episode_index", "index", "task_index")


def _as_transformed_dtype(values: Tensor) -> Tensor:
    """The dtype LeRobot's ``hf_transform_to_torch`` gives (``torch.tensor`` of Python numbers):
    floats -> float32, integers -> int64, bools stay bool."""
    if values.is_floating_point():
        return values.to(torch.float32)
    if values.dtype != torch.bool:
        return values.to(torch.int64)
    return values


def _load_images(hf, key: str) -> Tensor:
    """One image column as uint8 (N, C, H, W). The dataset's transform yields float CHW in [0, 1]
    (uint8 / 255); keeping uint8 in memory is 4x smaller, and / 255 at batch time gives the same floats."""
    raw = hf.with_format("numpy", columns=[key])[:][key]  # decoded in one pass, no per-row transform
    if not (isinstance(raw, np.ndarray) and raw.dtype == np.uint8):
        raise ValueError(
            f"InMemoryWindows keeps images as 8-bit frames of one size; `{key}` is not (got "
            f"{getattr(raw, 'dtype', type(raw).__name__)}): train this dataset with lerobot-train."
        )
    images = torch.from_numpy(raw)
    # grayscale "L" frames come as (N, H, W): one channel, as ToTensor gives
    return (images[:, None] if images.ndim == 3 else images.permute(0, 3, 1, 2)).contiguous()


class InMemoryWindows:
    """All frames of a LeRobotDataset as tensors; ``batch(indices)`` returns what LeRobotDataset's
    ``__getitem__`` + ``default_collate`` would return for those indices."""

    def __init__(self, dataset: LeRobotDataset, delta_timestamps: dict[str, list[float]] | None):
        meta = dataset.meta
        if meta.video_keys:
            raise ValueError(
                f"InMemoryWindows does not decode videos ({meta.video_keys}); train video datasets with lerobot-train."
            )
        self.fps = meta.fps
        self.tasks = [str(t) for t in meta.tasks.index]
        hf = dataset.hf_dataset
        # All numeric columns as numpy in one read: iterating ``hf[key]`` runs LeRobot's per-row torch
        # transform (~1 ms per 7 values), which dominated start-up on 20k-frame datasets (~20 s).
        numeric = [k for k, f in meta.features.items() if k in hf.column_names and f["dtype"] != "image"]
        columns = hf.with_format("numpy", columns=numeric)[:]
        self.columns: dict[str, Tensor] = {}
        for key, feature in meta.features.items():
            if key not in hf.column_names:
                continue
            if feature["dtype"] == "image":
                self.columns[key] = _load_images(hf, key)
            else:
                values = _as_transformed_dtype(torch.as_tensor(columns[key]))
                self.columns[key] = (
                    values.unsqueeze(-1) if values.ndim == 1 and key not in INDEX_KEYS else values
                )
        self.image_keys = [k for k, f in meta.features.items() if f["dtype"] == "image"]
        self._check_finite()
        episodes = self.columns["episode_index"].long()
        starts = torch.as_tensor(np.asarray(meta.episodes["dataset_from_index"]), dtype=torch.long)
        ends = torch.as_tensor(np.asarray(meta.episodes["dataset_to_index"]), dtype=torch.long)
        episode_ids = torch.as_tensor(np.asarray(meta.episodes["episode_index"]), dtype=torch.long)
        lookup_start = torch.zeros(int(episode_ids.max()) + 1, dtype=torch.long)
        lookup_end = torch.zeros_like(lookup_start)
        lookup_start[episode_ids], lookup_end[episode_ids] = starts, ends
        self.episode_start, self.episode_end = lookup_start[episodes], lookup_end[episodes]
        self.deltas = {
            key: torch.tensor([round(d * self.fps) for d in values], dtype=torch.long)
            for key, values in (delta_timestamps or {}).items()
        }
        self.num_frames = len(episodes)

    def __len__(self) -> int:
        return self.num_frames

    def _check_finite(self) -> None:
        """Refuse a dataset with NaN or inf in a float column, naming the episode and frame."""
        for key, values in self.columns.items():
            if key in INDEX_KEYS or not values.is_floating_point():
                continue
            bad = ~torch.isfinite(values.reshape(len(values), -1)).all(dim=1)
            if bool(bad.any()):
                row = int(bad.nonzero()[0])
                raise ValueError(
                    f"`{key}` holds NaN or inf in episode {int(self.columns['episode_index'][row])}, frame "
                    f"{int(self.columns['frame_index'][row])} (row {row}): clean the dataset before training."
                )

    def _values(self, key: str, rows: Tensor) -> Tensor:
        values = self.columns[key][rows]
        if key in self.image_keys:
            values = values.to(torch.float32) / 255.0
        return values

    def batch(self, indices: Tensor) -> dict:
        indices = torch.as_tensor(indices, dtype=torch.long)
        out: dict = {}
        for key in self.columns:
            if key in self.deltas:
                query = indices[:, None] + self.deltas[key][None, :]
                start, end = self.episode_start[indices, None], self.episode_end[indices, None]
                out[f"{key}_is_pad"] = (query < start) | (query >= end)
                out[key] = self._values(key, torch.maximum(start, torch.minimum(end - 1, query)))
            else:
                out[key] = self._values(key, indices)
        out["task"] = [self.tasks[i] for i in out["task_index"].tolist()]
        return out

    def sample(self, batch_size: int, generator: torch.Generator) -> dict:
        """A batch of ``batch_size`` frames drawn uniformly with replacement."""
        return self.batch(torch.randint(self.num_frames, (batch_size,), generator=generator))


class EpochSampler:
    """Batch indices that visit every frame once per epoch, in a new random order each epoch, as
    ``lerobot-train``'s ``DataLoader(shuffle=True, drop_last=False)`` does: an epoch is
    ``ceil(num_frames / batch_size)`` batches and its last one holds the remainder.

    ``state_dict()`` is the generator's state at the start of the current epoch plus the position in it,
    so a resumed run draws the same batches as one that never stopped.
    """

    def __init__(self, num_frames: int, batch_size: int, generator: torch.Generator):
        if num_frames < 1 or batch_size < 1:
            raise ValueError(
                f"EpochSampler needs frames and a batch size >= 1, got {num_frames}, {batch_size}."
            )
        self.num_frames, self.batch_size, self.generator = num_frames, batch_size, generator
        self.epoch = -1
        self._new_epoch()

    def _new_epoch(self) -> None:
        self.epoch += 1
        self._epoch_start_state = self.generator.get_state()
        self._order = torch.randperm(self.num_frames, generator=self.generator)
        self.cursor = 0

    def next_indices(self) -> Tensor:
        if self.cursor >= self.num_frames:
            self._new_epoch()
        indices = self._order[self.cursor : self.cursor + self.batch_size]
        self.cursor += len(indices)
        return indices

    def batches_per_epoch(self) -> int:
        return -(-self.num_frames // self.batch_size)

    def upcoming(self, count: int) -> list[Tensor]:
        """The index batches of the next ``count`` calls of :meth:`next_indices` (fewer where the current
        epoch ends first; a new epoch's when this one is done), without moving the sampler except to
        start that new epoch, which the next call would start anyway."""
        if self.cursor >= self.num_frames:
            self._new_epoch()
        starts = range(
            self.cursor, min(self.num_frames, self.cursor + count * self.batch_size), self.batch_size
        )
        return [self._order[start : start + self.batch_size] for start in starts]

    def state_dict(self) -> dict[str, Tensor]:
        return {
            "state": self._epoch_start_state,
            "cursor": torch.tensor(self.cursor),
            "epoch": torch.tensor(self.epoch),
        }

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        """Restore :meth:`state_dict`'s epoch and position; a bare generator state (``{"state"}``, from a
        checkpoint without a position) starts a new epoch from it."""
        self.generator.set_state(state["state"])
        self.epoch = int(state.get("epoch", torch.tensor(0))) - 1
        self._new_epoch()
        self.cursor = int(state.get("cursor", torch.tensor(0)))


# preprocessed training data kept ahead of the loop, at most this many bytes of it (and MAX_AHEAD batches)
PREPARED_BYTES = 32 * 2**20
MAX_AHEAD = 256


class PreparedBatches:
    """The batches an :class:`EpochSampler` draws, gathered and preprocessed many at a time: one
    ``windows.batch`` and one ``preprocess`` call over the indices of the next batches of the epoch, then
    split back into batches (views). The preprocessor's steps act on each sample alone (normalisation,
    the key input), so each batch holds exactly the values it would get on its own; the sampler still
    moves one batch per :meth:`next`, so its saved state is the loop's position."""

    def __init__(self, windows: InMemoryWindows, preprocess, sampler: EpochSampler):
        self.windows, self.preprocess, self.sampler = windows, preprocess, sampler
        self.ahead = 1  # batches prepared per call, set from the first batch's size
        self._ready: deque[dict] = deque()

    def next(self) -> dict:
        if not self._ready:
            self._ready.extend(self._prepare(self.sampler.upcoming(self.ahead)))
            if self.ahead == 1:  # the first batch tells the size of one
                self.ahead = max(1, min(MAX_AHEAD, PREPARED_BYTES // max(1, batch_bytes(self._ready[0]))))
        self.sampler.next_indices()
        return self._ready.popleft()

    def _prepare(self, index_batches: list[Tensor]) -> list[dict]:
        sizes = [len(indices) for indices in index_batches]
        merged = self.preprocess(self.windows.batch(torch.cat(index_batches)))
        return split_batch(merged, sizes)


def batch_bytes(batch: dict) -> int:
    return sum(v.numel() * v.element_size() for v in batch.values() if isinstance(v, Tensor))


def split_batch(batch: dict, sizes: list[int]) -> list[dict]:
    """A batch of ``sum(sizes)`` samples as batches of ``sizes``: tensors and lists along their first axis
    (views), anything else (a value for the whole batch) in each."""
    total = sum(sizes)
    parts: list[dict] = [{} for _ in sizes]
    for key, value in batch.items():
        if isinstance(value, Tensor) and value.ndim and value.shape[0] == total:
            pieces = value.split(sizes)
        elif isinstance(value, list) and len(value) == total:
            bounds = np.cumsum([0, *sizes])
            pieces = [value[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        else:
            pieces = [value] * len(sizes)
        for part, piece in zip(parts, pieces, strict=True):
            part[key] = piece
    return parts
