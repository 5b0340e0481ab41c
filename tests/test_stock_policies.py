"""Stock LeRobot policies (ACT, Diffusion) train and evaluate in the benchmark on the same MuJoCo data,
exposed as observation.state + observation.environment_state (which they require without cameras)."""

from __future__ import annotations

import json


def test_act_and_diffusion_run_through_the_sweep(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.bench.sweep import sweep

    small = {
        "dim_model": 32,
        "n_heads": 2,
        "dim_feedforward": 64,
        "n_encoder_layers": 1,
        "n_decoder_layers": 1,
    }
    config = {
        "out": str(tmp_path / "bench"),
        "seeds": [0],
        "steps": 3,
        "batch_size": 8,
        "eval_episodes": 1,
        "eval_batch_size": 1,
        "benchmarks": [
            {
                "name": "hopper",
                "task": "Hopper-v5",
                "pomdp": "positions_only",
                "frames": 100,
                "episode_length": 10,
                "demonstrator": "random",
            }
        ],
        "methods": [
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
        ],
    }
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    table = sweep(path, jobs=2)
    assert set(table["hopper"]) == {"act", "diffusion"}
    root = tmp_path / "bench/datasets/hopper__agent_pos+environment_state"
    dataset = LeRobotDataset("local/hopper__agent_pos+environment_state", root=root)
    item = dataset[3]
    assert (item["observation.state"] == item["observation.environment_state"]).all()
    for name in ("act", "diffusion"):
        metrics = json.loads((tmp_path / f"bench/runs/hopper/{name}/seed0/metrics.json").read_text())
        assert metrics["n_episodes"] == 1
