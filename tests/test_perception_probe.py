"""The perception probe: held-out R² in [0, 1], and motion read from a stack that one frame cannot give."""

from __future__ import annotations

import numpy as np
import PIL.Image
import pytest
import torch

from lerobot_primenet.bench.perception_probe import ProbeConfig, r2, run_probe
from lerobot_primenet.envs.urban_driving_spec import IMAGE_KEY, PRIVILEGED_FEATURES


def moving_block_recording(root, episodes: int = 16, length: int = 20, size: int = 40):
    """Frames of a bright block that moves right at a per-episode speed (0-3 px a frame) from a random
    start: the speed is visible in two frames and not in one."""
    from lerobot.datasets import LeRobotDataset

    features = {
        IMAGE_KEY: {"dtype": "image", "shape": (size, size, 1), "names": ["height", "width", "channels"]},
        "expert.state": {"dtype": "float32", "shape": (len(PRIVILEGED_FEATURES),), "names": None},
        "action": {"dtype": "float32", "shape": (2,), "names": None},
    }
    dataset = LeRobotDataset.create(
        repo_id="test/blocks", fps=5, features=features, root=root, use_videos=False
    )
    rng = np.random.default_rng(0)
    for episode in range(episodes):
        speed, start = episode % 4, rng.integers(0, size)
        for t in range(length):
            image = np.zeros((size, size, 1), dtype=np.uint8)
            x = (start + speed * t) % (size - 6)
            image[14:26, x : x + 6] = 255
            state = rng.normal(size=len(PRIVILEGED_FEATURES)).astype(np.float32)
            state[PRIVILEGED_FEATURES.index("speed")] = speed
            action = np.array([speed / 3, 0.0], dtype=np.float32)
            frame = PIL.Image.fromarray(image[..., 0], mode="L")  # 8-bit grayscale, as the recorder writes it
            dataset.add_frame({IMAGE_KEY: frame, "expert.state": state, "action": action, "task": "blocks"})
        dataset.save_episode()
    dataset.finalize()
    return dataset


def block_probe(root, steps: int) -> ProbeConfig:
    """The probe of a moving-block recording, with the driving targets (its state has their layout)."""
    return ProbeConfig(
        dataset_root=str(root), repo_id="test/blocks", env_type="urban_driving", history=2, steps=steps
    )


def test_r2_is_one_for_a_perfect_fit_and_clipped_at_zero():
    actual = torch.tensor([[0.0], [1.0], [2.0], [3.0]])
    assert r2(actual, actual) == 1.0
    assert r2(torch.full_like(actual, 1.5), actual) == 0.0
    assert r2(-actual, actual) == 0.0


def test_the_stack_reads_the_speed_a_single_frame_cannot(tmp_path):
    moving_block_recording(tmp_path / "blocks")
    cfg = block_probe(tmp_path / "blocks", steps=150)
    result = run_probe(cfg)
    assert result["shortcuts"] == ["speed", "previous_action"]
    for scores in result["r2"].values():
        assert list(scores) == ["speed", "previous_action", "light_state", "gap_ahead"]
        assert all(0.0 <= v <= 1.0 for v in scores.values())
    assert result["r2"]["stack"]["speed"] > 0.6
    assert result["r2"]["stack"]["speed"] > result["r2"]["single_frame"]["speed"] + 0.3
    assert result["r2"]["stack"]["light_state"] < 0.2  # noise in this recording: nothing to read


@pytest.mark.slow  # records a few driving routes
def test_probe_runs_on_a_driving_recording(tmp_path):
    from primenet_test_utils import record_driving

    record_driving(tmp_path / "d", "local/d", frames=60, episode_length=15)
    result = run_probe(ProbeConfig(dataset_root=str(tmp_path / "d"), repo_id="local/d", steps=5))
    assert result["env_type"] == "urban_driving"  # read from the recording
    assert result["held_out_windows"] > 0
    assert all(0.0 <= v <= 1.0 for scores in result["r2"].values() for v in scores.values())


def test_small_frames_take_the_policies_shallower_encoder(tmp_path):
    """A frame too small for three convolutions is probed with the channels its policies use."""
    moving_block_recording(tmp_path / "small", episodes=4, length=10, size=24)
    cfg = block_probe(tmp_path / "small", steps=5)
    with pytest.raises(ValueError, match="too small for the CNN encoder"):
        run_probe(cfg)
    cfg.encoder_channels = [32, 64]
    result = run_probe(cfg)
    assert all(0.0 <= v <= 1.0 for scores in result["r2"].values() for v in scores.values())


def test_a_recording_that_is_not_the_plugins_names_what_is_missing(tmp_path):
    moving_block_recording(tmp_path / "blocks", episodes=4, length=5)
    with pytest.raises(FileNotFoundError, match="not recorded by lerobot_primenet"):
        run_probe(ProbeConfig(dataset_root=str(tmp_path / "blocks"), repo_id="test/blocks", steps=1))
