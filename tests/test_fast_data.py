"""The in-memory fast path returns exactly LeRobotDataset's batches for the same indices."""

from __future__ import annotations

import pytest
import torch
from torch.utils.data import default_collate

from lerobot_primenet.fast_data import InMemoryWindows


def assert_same_batch(expected: dict, actual: dict):
    assert set(expected) == set(actual)
    for key, value in expected.items():
        if isinstance(value, torch.Tensor):
            assert actual[key].dtype == value.dtype, key
            torch.testing.assert_close(actual[key], value, rtol=0, atol=0, msg=key)
        elif isinstance(value, (list, tuple)):
            assert list(actual[key]) == list(value), key
        else:  # a value for the whole batch (the preprocessor's reward / done / info placeholders)
            assert actual[key] == value, key


@pytest.mark.parametrize("kind", ["state", "image"])
def test_fast_windows_equal_lerobot_dataset_windows(state_dataset, image_dataset, kind):
    from lerobot.datasets import LeRobotDataset

    source = state_dataset if kind == "state" else image_dataset
    fps = source.fps
    deltas = {
        key: [-2 / fps, -1 / fps, 0.0] for key in source.meta.features if key.startswith("observation.")
    }
    deltas["action"] = [-1 / fps, 0.0, 1 / fps, 2 / fps]  # also pads past the episode end
    reference = LeRobotDataset(source.repo_id, root=source.root, delta_timestamps=deltas)
    fast = InMemoryWindows(LeRobotDataset(source.repo_id, root=source.root), deltas)
    episode_length = 30 if kind == "state" else 30
    indices = [0, 1, 2, episode_length - 2, episode_length - 1, episode_length, episode_length + 1, 17]
    expected = default_collate([reference[i] for i in indices])
    actual = fast.batch(torch.tensor(indices))
    assert_same_batch(expected, actual)
    assert actual["observation.state_is_pad"][0].tolist() == [True, True, False]
    assert actual["action_is_pad"][4].tolist() == [False, False, True, True]  # last frame of episode 0


def test_video_datasets_are_refused_with_a_clear_error(monkeypatch, state_dataset):
    from lerobot.datasets import LeRobotDataset

    dataset = LeRobotDataset(state_dataset.repo_id, root=state_dataset.root)
    monkeypatch.setattr(type(dataset.meta), "video_keys", property(lambda self: ["observation.images.cam"]))
    with pytest.raises(ValueError, match="does not decode videos"):
        InMemoryWindows(dataset, None)


def test_fast_train_checkpoint_runs_in_lerobot_eval(tmp_path, monkeypatch):
    import json

    from conftest import make_dataset
    from primenet_test_utils import lerobot_script

    make_dataset(tmp_path / "dataset", n_episodes=2, episode_length=20)
    monkeypatch.chdir(tmp_path)
    lerobot_script(
        monkeypatch,
        "primenet-train-fast",
        [
            "--policy.type=fca",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=test/tiny",
            f"--dataset.root={tmp_path / 'dataset'}",
            "--dataset.use_imagenet_stats=false",
            "--steps=6",
            "--batch_size=8",
            "--save_freq=3",
            "--log_freq=3",
            "--wandb.enable=false",
            f"--output_dir={tmp_path / 'run'}",
        ],
    )
    log = (tmp_path / "run/train_log.csv").read_text().splitlines()
    assert log[0].startswith("step,loss") and len(log) == 3
    checkpoint = tmp_path / "run/checkpoints/last/pretrained_model"
    assert json.loads((checkpoint / "config.json").read_text())["type"] == "fca"
    assert (tmp_path / "run/checkpoints/000003/training_state").is_dir()  # resumable like lerobot-train's
    lerobot_script(
        monkeypatch,
        "lerobot-eval",
        [
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            "--env.type=mujoco_pomdp",
            "--env.task=Hopper-v5",
            "--env.episode_length=5",
            "--env.render_every=0",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    assert json.loads((tmp_path / "eval/eval_info.json").read_text())["overall"]["n_episodes"] == 1


@pytest.mark.parametrize("kind", ["state", "image"])
def test_batches_prepared_ahead_are_the_batches_made_one_at_a_time(
    state_dataset, image_dataset, kind, monkeypatch
):
    """Gathered and preprocessed many at a time, over epoch ends, each batch holds what it would hold
    alone, and the sampler stands where a one-at-a-time loop leaves it."""
    from primenet_test_utils import build_policy, history_dataset

    import lerobot_primenet.fast_data as fast_data
    from lerobot_primenet.fast_data import EpochSampler, PreparedBatches

    source = state_dataset if kind == "state" else image_dataset
    policy, preprocessor, _ = build_policy(source, image_feature_dim=16)
    dataset = history_dataset(source, policy.config)
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    monkeypatch.setattr(fast_data, "MAX_AHEAD", 7)  # several preparations in an epoch, one cut by its end
    one, ahead = (EpochSampler(len(windows), 9, torch.Generator().manual_seed(5)) for _ in range(2))
    prepared = PreparedBatches(windows, preprocessor, ahead)
    for _ in range(3 * one.batches_per_epoch() + 2):
        assert_same_batch(preprocessor(windows.batch(one.next_indices())), prepared.next())
        assert ahead.cursor == one.cursor and ahead.epoch == one.epoch
    assert prepared.ahead == 7
    assert all(
        torch.equal(a, b) for a, b in zip(one.state_dict().values(), ahead.state_dict().values(), strict=True)
    )
