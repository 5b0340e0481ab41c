"""Copycat diagnostics give the expected answers on hand-made policies."""

from __future__ import annotations

import pytest
import torch
from primenet_test_utils import build_policy

from lerobot_primenet.diagnostics import do_x, run_diagnostics, sample_windows
from lerobot_primenet.policies.bc.modeling_bc import BCPolicy


class FrameDifferencePolicy(BCPolicy):
    """Hand-made copycat: acts on x_t - x_{t-1}, a velocity-like feature that tracks the last action."""

    def predict(self, history, key):
        state = history["observation.state"]
        return 5.0 * (state[:, -1, :3] - state[:, -2, :3]) + 0.0 * self.network(history)[0]


def test_do_x_is_zero_for_a_current_frame_policy_and_high_for_a_copycat(state_dataset):
    current_only, pre, post = build_policy(state_dataset, "bc", observation_input="key")
    report = run_diagnostics(current_only, pre, post, state_dataset, samples=50)
    assert report["dox_action_change"] == 0.0

    copycat, pre, post = build_policy(state_dataset, "bc")
    copycat.__class__ = FrameDifferencePolicy
    report = run_diagnostics(copycat, pre, post, state_dataset, samples=50)
    assert report["dox_action_change"] > 0.5
    assert report["samples"] == 50


class NoisyCurrentFramePolicy(BCPolicy):
    """Hand-made sampling policy (like Diffusion): current frame plus fresh noise at every call."""

    def predict(self, history, key):
        state = history["observation.state"]
        return state[:, -1, :3] + torch.randn(len(state), 3) + 0.0 * self.network(history)[0]


def test_do_x_does_not_count_a_sampling_policys_noise_as_history_use(state_dataset):
    policy, pre, post = build_policy(state_dataset, "bc")
    policy.__class__ = NoisyCurrentFramePolicy
    report = run_diagnostics(policy, pre, post, state_dataset, samples=50)
    assert report["dox_action_change"] == 0.0
    windows = sample_windows(state_dataset, policy, 20, seed=0)
    before = torch.random.get_rng_state()
    do_x(policy, pre, post, windows)
    assert torch.equal(torch.random.get_rng_state(), before)  # the caller's random state is untouched


def test_probe_reads_previous_action_information_from_the_embedding(state_dataset):
    policy, pre, post = build_policy(state_dataset, "bc")
    report = run_diagnostics(policy, pre, post, state_dataset, samples=80)
    # Actions are a function of the (observed) state, so a_{t-1} is decodable from a history embedding.
    assert report["probe_r2_prev_action_from_embedding"] > 0.5
    assert -1.0 < report["probe_r2_prev_action_from_current_action"] <= 1.0


def test_speed_probe_reads_the_speed_from_the_history_embedding(state_dataset):
    policy, pre, post = build_policy(state_dataset, "bc")
    assert "probe_r2_speed_from_embedding" not in run_diagnostics(
        policy, pre, post, state_dataset, samples=80
    )
    # the first state dimension of the current frame stands in for the ego speed
    probe = {"samples": 80, "speed_key": "observation.state"}
    assert run_diagnostics(policy, pre, post, state_dataset, **probe)["probe_r2_speed_from_embedding"] > 0.5
    last = policy.network.trunk[-1][0]  # the last hidden layer's Linear
    with torch.no_grad():  # a constant embedding carries nothing about the speed
        last.weight.zero_()
        last.bias.zero_()
    assert run_diagnostics(policy, pre, post, state_dataset, **probe)["probe_r2_speed_from_embedding"] < 0.1


@pytest.mark.parametrize("fusion", ["output", "late"])
def test_do_zeta_reports_how_much_the_main_module_follows_its_prime(state_dataset, fusion):
    policy, pre, post = build_policy(state_dataset, "primenet", fusion=fusion)
    main = policy.model.main
    layer = main.output_fusion if fusion == "output" else main.head  # where zeta (the last 3 inputs) enters
    with torch.no_grad():  # make f ignore zeta: zero the weights on the zeta inputs
        layer.weight[:, -3:] = 0.0
    assert run_diagnostics(policy, pre, post, state_dataset, samples=40)["dozeta_effect"] == pytest.approx(
        0.0
    )
    with torch.no_grad():
        layer.weight[:, -3:] = 10.0 * torch.eye(3)
    assert run_diagnostics(policy, pre, post, state_dataset, samples=40)["dozeta_effect"] > 5.0


def test_diagnostics_command_on_a_saved_checkpoint(state_dataset, tmp_path):
    import json
    from pathlib import Path

    from lerobot_primenet.diagnostics import main

    artifact = Path(__file__).parent / "artifacts" / "primenet_v0_1_0"
    out = tmp_path / "report.json"
    main(
        [
            f"--policy_path={artifact}",
            f"--dataset_root={state_dataset.root}",
            "--repo_id=test/tiny",
            "--samples=30",
            f"--out={out}",
        ]
    )
    report = json.loads(out.read_text())
    assert report["policy_type"] == "primenet" and report["samples"] == 30
    assert {"dox_action_change", "dozeta_effect", "probe_r2_prev_action_from_embedding"} <= set(report)
