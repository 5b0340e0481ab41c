"""PrimeNet's defaults are the paper's MuJoCo settings (sections 3-4, appendix G); where a default is
not the paper's, the test names the deviation and the protocol config that undoes it."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from lerobot.optim.optimizers import AdamConfig

from lerobot_primenet.bench.config import SweepConfig
from lerobot_primenet.policies.primenet import PrimeNetConfig

REPO = Path(__file__).resolve().parents[1]


def test_primenet_defaults_are_the_papers_mujoco_settings():
    cfg = PrimeNetConfig()
    # "We stack 2 frames to form the observation history"; the key input is k(x) = x_t
    assert cfg.n_obs_steps == 2 and cfg.key_input == "last_frame"
    # zeta = g(k(x)) primes f, which sees the whole history and stop-gradient(zeta)
    assert (cfg.priming_input, cfg.main_input, cfg.zeta_source) == ("key", "history", "output")
    assert cfg.stop_gradient is True
    # jointly trained with the BC loss on both outputs, equally weighted
    assert cfg.training_mode == "joint" and cfg.priming_loss_weight == 1.0
    # appendix G: three-layer MLPs for g and f, zeta concatenated to f's output before a final layer
    assert cfg.hidden_dims == (256, 256) and cfg.fusion == "auto"
    # "MSE loss and Adam optimizer ... a learning rate of 1e-4 ... linear learning rate decay"
    assert cfg.loss == "mse" and cfg.lr_schedule == "linear_decay"
    optimizer = cfg.get_optimizer_preset()
    assert isinstance(optimizer, AdamConfig) and optimizer.lr == 1e-4 and optimizer.weight_decay == 0.0
    # Adam with torch's fused kernel: the same update up to float rounding (test_training_loop_parity.py)
    assert (
        optimizer.type == "fused_adam"
        and optimizer.build([torch.nn.Parameter(torch.zeros(1))]).defaults["fused"]
    )


def test_the_one_deviation_is_lerobots_gradient_clipping_and_the_protocol_config_removes_it():
    """LeRobot's AdamConfig clips gradients at norm 10 and the plugin keeps that default for every
    policy type; the paper mentions no clipping, so each benchmark of the paper's protocol sets 0, with
    the paper's learning rate per task (Hopper 1e-5, HalfCheetah and Ant 1e-4) and 1000 epochs."""
    assert PrimeNetConfig().optimizer_grad_clip_norm == AdamConfig().grad_clip_norm == 10.0
    paper = SweepConfig.load(REPO / "configs/paper_mujoco.json")
    lr = {b.task: b.policy_overrides["optimizer_lr"] for b in paper.benchmarks}
    assert lr == {"Hopper-v5": 1e-5, "HalfCheetah-v5": 1e-4, "Ant-v5": 1e-4}
    for bench in paper.benchmarks:
        assert bench.policy_overrides["optimizer_grad_clip_norm"] == 0.0
        assert bench.epochs == 1000 and bench.pomdp == "noisy_velocity"
    assert paper.batch_size == 64 and paper.score_last == 3
    # demonstrations: 20k samples on Hopper, 10k on HalfCheetah and Ant; Ant without contact forces
    frames = {b.task: b.frames for b in paper.benchmarks}
    assert frames == {"Hopper-v5": 20_000, "HalfCheetah-v5": 10_000, "Ant-v5": 10_000}
    ant = next(b for b in paper.benchmarks if b.task == "Ant-v5")
    assert ant.env_options == {"contact_forces": False}
    # the paper's methods, PrimeNet plainly (no overrides)
    primenet = paper.method("primenet")
    assert primenet.policy_type == "primenet" and primenet.overrides == {}
    assert json.loads((REPO / "configs/methods/primenet.json").read_text()) == {
        "name": "primenet",
        "policy_type": "primenet",
    }
