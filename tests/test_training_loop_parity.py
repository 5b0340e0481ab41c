"""The training loop's shortcuts change no number: :func:`optimization_steps` (multi-tensor Adam where the
preset left torch's default, the preprocessor without the check the in-memory windows already made)
gives the same loss at every step and the same final weights, bit for bit, as the plain loop (the
optimizer as the preset built it, the whole saved preprocessor) on the same batches. The presets' fused
Adam is Adam up to float rounding."""

from __future__ import annotations

import copy

import pytest
import torch
from primenet_test_utils import build_policy, history_dataset

from lerobot_primenet.common.method_registry import METHODS
from lerobot_primenet.fast_data import EpochSampler, InMemoryWindows
from lerobot_primenet.training import (
    match_saved_kernels,
    optimization_steps,
    use_multi_tensor_kernels,
    without_redundant_checks,
)

STEPS = 200


def plain_loop(policy, preprocessor, windows, sampler, optimizer, steps: int) -> list[float]:
    """The loop as written before the shortcuts: every saved preprocessor step, the optimizer as built."""
    policy.train()
    losses = []
    for _ in range(steps):
        loss, _ = policy.forward(preprocessor(windows.batch(sampler.next_indices())))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses


@pytest.mark.parametrize("fused", [True, False], ids=["fused_preset", "plain_adam_preset"])
@pytest.mark.parametrize("policy_type", sorted(METHODS))
def test_the_loop_gives_the_plain_loops_losses_and_weights_bit_for_bit(state_dataset, policy_type, fused):
    runs = train_twice(state_dataset, policy_type, fused, ("plain", "loop"))
    (plain_losses, plain_weights, plain_kernels), (losses, weights, kernels) = runs["plain"], runs["loop"]
    # torch's CPU default (single-tensor) becomes multi-tensor in the loop; a fused preset stays fused
    assert plain_kernels == ((True, None) if fused else (None, None))
    assert kernels == ((True, None) if fused else (None, True))
    assert losses == plain_losses
    assert plain_weights.keys() == weights.keys()
    assert all(torch.equal(plain_weights[k], weights[k]) for k in weights)


def test_the_fused_preset_is_adam_up_to_float_rounding(state_dataset):
    fused = train_twice(state_dataset, "primenet", True, ("loop",))["loop"]
    plain = train_twice(state_dataset, "primenet", False, ("loop",))["loop"]
    assert fused[1].keys() == plain[1].keys()
    for k in plain[1]:
        torch.testing.assert_close(fused[1][k], plain[1][k], rtol=1e-4, atol=1e-5)
    assert fused[0] == pytest.approx(plain[0], rel=1e-4)


def train_twice(state_dataset, policy_type: str, fused: bool, names: tuple[str, ...]) -> dict:
    """``STEPS`` steps of the same policy on the same batches, once per name ("plain": :func:`plain_loop`,
    "loop": :func:`optimization_steps`): each run's losses, final weights and (fused, foreach) choice."""
    torch.manual_seed(0)
    policy, preprocessor, _ = build_policy(
        state_dataset, policy_type, optimizer_lr=1e-3, optimizer_fused=fused
    )
    dataset = history_dataset(state_dataset, policy.config)
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    runs = {}
    for name in names:
        model = copy.deepcopy(policy)
        optimizer = model.config.get_optimizer_preset().build(model.get_optim_params())
        sampler = EpochSampler(len(windows), 8, torch.Generator().manual_seed(3))
        torch.manual_seed(1)  # a method that draws in training (history dropout) draws the same
        if name == "plain":
            losses = plain_loop(model, preprocessor, windows, sampler, optimizer, STEPS)
        else:
            steps = optimization_steps(model, preprocessor, windows, sampler, optimizer, None, 0, 1, STEPS)
            losses = [loss.item() for _, loss, _, _ in steps]
        group = optimizer.param_groups[0]
        runs[name] = (losses, model.state_dict(), (group["fused"], group["foreach"]))
    return runs


def test_the_training_view_drops_only_the_repeated_check_and_leaves_the_saved_pipeline(state_dataset):
    policy, preprocessor, _ = build_policy(state_dataset)
    names = [type(s).__name__ for s in preprocessor.steps]
    view = without_redundant_checks(preprocessor)
    assert [type(s).__name__ for s in view.steps] == [
        n for n in names if n != "PrimeNetObservationCheckProcessorStep"
    ]
    assert len(view.steps) == len(names) - 1
    assert [type(s).__name__ for s in preprocessor.steps] == names  # the saved one keeps its check


def test_an_optimizer_whose_preset_chose_its_kernels_keeps_them():
    weights = [torch.nn.Parameter(torch.zeros(3))]
    chosen = torch.optim.Adam(weights, foreach=False)
    use_multi_tensor_kernels(chosen)
    assert chosen.param_groups[0]["foreach"] is False
    sgd = torch.optim.SGD(weights, lr=0.1)
    use_multi_tensor_kernels(sgd)
    assert sgd.param_groups[0]["foreach"] is True


@pytest.mark.parametrize(
    "saved_choice",
    [{}, {"foreach": True}, {"fused": True}],
    ids=["torch_default", "multi_tensor", "fused"],
)
@pytest.mark.parametrize("new_choice", [{}, {"fused": True}], ids=["new_default", "new_fused"])
def test_a_saved_optimizer_state_of_any_kernel_choice_loads_and_keeps_its_kernel(
    tmp_path, saved_choice, new_choice
):
    from lerobot.optim.optimizers import load_optimizer_state, save_optimizer_state

    weights = [torch.nn.Parameter(torch.ones(3))]
    saved = torch.optim.Adam(weights, **saved_choice)
    weights[0].grad = torch.ones(3)
    saved.step()
    save_optimizer_state(saved, tmp_path)
    resumed = torch.optim.Adam(weights, **new_choice)  # whatever the new run's preset chose
    use_multi_tensor_kernels(resumed)
    match_saved_kernels(resumed, tmp_path)
    load_optimizer_state(resumed, tmp_path)
    assert torch.equal(resumed.state_dict()["state"][0]["exp_avg"], saved.state_dict()["state"][0]["exp_avg"])
    use_multi_tensor_kernels(resumed)  # as the loop does
    group = resumed.param_groups[0]
    if saved_choice.get("fused"):
        assert group["fused"] is True and not group["foreach"]
    else:
        assert group["foreach"] is True and not group["fused"]
    resumed.step()  # the restored kernel runs on the restored state
