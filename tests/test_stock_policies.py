"""Stock LeRobot policies (ACT, Diffusion, VQ-BeT) train and evaluate in the benchmark on the same data:
MuJoCo exposed as observation.state + observation.environment_state (which they require without
cameras), driving frames in 3 channels beside a blank state."""

from __future__ import annotations

import json

import pytest

pytestmark = pytest.mark.slow  # whole sweeps: recording, training and evaluation runs


def run_tiny_sweep(
    tmp_path, monkeypatch, benchmark: dict, methods: list[dict], steps: int, batch_size: int
) -> dict:
    """One seed, one evaluation episode: the sweep end to end at a smoke-test budget (in this process)."""
    from primenet_test_utils import sweep_runs_in_process

    from lerobot_primenet.bench.sweep import sweep

    sweep_runs_in_process(monkeypatch)
    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "steps": steps,
        "batch_size": batch_size,
        "eval_episodes": 1,
        "eval_batch_size": 1,
        "benchmarks": [benchmark],
        "methods": methods,
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    return sweep(path, jobs=2)


def test_act_and_diffusion_run_through_the_sweep(tmp_path, monkeypatch):
    from lerobot.datasets import LeRobotDataset

    small = {
        "dim_model": 32,
        "n_heads": 2,
        "dim_feedforward": 64,
        "n_encoder_layers": 1,
        "n_decoder_layers": 1,
    }
    hopper = {
        "name": "hopper",
        "task": "Hopper-v5",
        "pomdp": "positions_only",
        "frames": 100,
        "episode_length": 10,
        "demonstrator": "random",
    }
    methods = [
        {
            "name": "act",
            "policy_type": "act",
            "observation_keys": ["agent_pos", "environment_state"],
            "overrides": {
                "chunk_size": 5,
                "n_action_steps": 1,
                "latent_dim": 8,
                "pretrained_backbone_weights": None,
                **small,
            },
        },
        {
            "name": "diffusion",
            "policy_type": "diffusion",
            "observation_keys": ["agent_pos", "environment_state"],
            "overrides": {
                "horizon": 8,
                "n_action_steps": 4,
                "down_dims": [16, 32],
                "num_inference_steps": 3,
                "pretrained_backbone_weights": None,
            },
        },
    ]
    table = run_tiny_sweep(tmp_path, monkeypatch, hopper, methods, steps=3, batch_size=8)
    assert set(table["hopper"]) == {"act", "diffusion"}
    root = tmp_path / "bench/datasets/hopper__agent_pos+environment_state"
    dataset = LeRobotDataset("local/hopper__agent_pos+environment_state", root=root)
    item = dataset[3]
    assert (item["observation.state"] == item["observation.environment_state"]).all()
    for name in ("act", "diffusion"):
        metrics = json.loads((tmp_path / f"bench/runs/hopper/{name}/seed0/metrics.json").read_text())
        assert metrics["n_episodes"] == 1


def test_act_diffusion_and_vqbet_run_through_the_sweep_on_driving(tmp_path, monkeypatch):
    """The driving frames go to the stock policies' torchvision backbones as 3 channels, with the blank
    state Diffusion and VQ-BeT require; evaluation reads that layout back from each checkpoint."""
    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.diagnostics import load_checkpoint
    from lerobot_primenet.tasks.urban_driving import observation_layout as driving_observation_layout

    stock = {"image_channels": 3, "blank_state": True}
    driving = {
        "name": "driving",
        "env": "urban_driving",
        "frames": 60,
        "episode_length": 20,
        "demonstrator": "rule",
        "policy_overrides": {"n_obs_steps": 7},
        "suites": ["empty"],
    }
    methods = [
        {
            "name": "act",
            "policy_type": "act",
            "env_overrides": stock,
            "overrides": {
                "n_obs_steps": 1,
                "chunk_size": 5,
                "n_action_steps": 1,
                "dim_model": 32,
                "n_heads": 2,
                "dim_feedforward": 64,
                "n_encoder_layers": 1,
                "n_decoder_layers": 1,
                "pretrained_backbone_weights": None,
            },
        },
        {
            "name": "diffusion",
            "policy_type": "diffusion",
            "env_overrides": stock,
            "overrides": {
                "n_obs_steps": 2,
                "horizon": 8,
                "n_action_steps": 4,
                "down_dims": [16, 32],
                "num_inference_steps": 3,
                "crop_shape": [56, 112],
                "pretrained_backbone_weights": None,
            },
        },
        {
            "name": "vqbet",
            "policy_type": "vqbet",
            "env_overrides": stock,
            "overrides": {
                "n_obs_steps": 2,
                "crop_shape": [56, 112],
                "n_vqvae_training_steps": 2,  # then 2 steps of its GPT: both phases run
                "gpt_n_layer": 1,
                "gpt_n_head": 2,
                "gpt_input_dim": 32,
                "gpt_output_dim": 32,
                "gpt_hidden_dim": 32,
                "pretrained_backbone_weights": None,
            },
        },
    ]
    table = run_tiny_sweep(tmp_path, monkeypatch, driving, methods, steps=4, batch_size=4)
    assert set(table["driving"]) == {"act", "diffusion", "vqbet"}
    name = "driving__blank_state=true__image_channels=3"
    item = LeRobotDataset(f"local/{name}", root=tmp_path / "bench/datasets" / name)[5]
    frame = item["observation.images.top"]
    assert frame.shape == (3, 64, 128) and (frame == frame[:1]).all()  # grayscale in 3 channels
    assert (item["observation.state"] == 0).all()
    for method in ("act", "diffusion", "vqbet"):
        run = tmp_path / f"bench/runs/driving/{method}/seed0"
        metrics = json.loads((run / "metrics.json").read_text())
        assert metrics["levels"]["empty"]["n_episodes"] == 1
        policy, _, _ = load_checkpoint(run / "train/checkpoints/last/pretrained_model")
        assert driving_observation_layout(policy.config) == stock
    header = (tmp_path / "bench/runs/driving/vqbet/seed0/train/train_log.csv").read_text().splitlines()[0]
    assert "recon_l1_error" in header and "classification_loss" in header  # VQ-VAE phase, then GPT phase
