"""The training loop's shortcuts change no number: :func:`optimization_steps` (multi-tensor Adam, the
preprocessor without the check the in-memory windows already made) gives the same loss at every step
and the same final weights, bit for bit, as the plain loop (torch's default single-tensor Adam, the
whole saved preprocessor) on the same batches."""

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


@pytest.mark.parametrize("policy_type", sorted(METHODS))
def test_the_loop_gives_the_plain_loops_losses_and_weights_bit_for_bit(state_dataset, policy_type):
    torch.manual_seed(0)
    policy, preprocessor, _ = build_policy(state_dataset, policy_type, optimizer_lr=1e-3)
    dataset = history_dataset(state_dataset, policy.config)
    windows = InMemoryWindows(dataset, dataset.delta_timestamps)
    runs = {}
    for name in ("plain", "loop"):
        model = copy.deepcopy(policy)
        optimizer = model.config.get_optimizer_preset().build(model.get_optim_params())
        assert optimizer.param_groups[0]["foreach"] is None  # torch's choice: single-tensor on CPU
        sampler = EpochSampler(len(windows), 8, torch.Generator().manual_seed(3))
        torch.manual_seed(1)  # a method that draws in training (history dropout) draws the same
        if name == "plain":
            losses = plain_loop(model, preprocessor, windows, sampler, optimizer, STEPS)
        else:
            steps = optimization_steps(model, preprocessor, windows, sampler, optimizer, None, 0, 1, STEPS)
            losses = [loss.item() for _, loss, _, _ in steps]
            assert optimizer.param_groups[0]["foreach"] is True
        runs[name] = (losses, model.state_dict())
    (plain_losses, plain_weights), (losses, weights) = runs["plain"], runs["loop"]
    assert losses == plain_losses
    assert plain_weights.keys() == weights.keys()
    assert all(torch.equal(plain_weights[k], weights[k]) for k in weights)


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


@pytest.mark.parametrize("saved_choice", [None, True], ids=["torch_default", "multi_tensor"])
def test_a_saved_optimizer_state_of_either_kernel_choice_loads(tmp_path, saved_choice):
    from lerobot.optim.optimizers import load_optimizer_state, save_optimizer_state

    weights = [torch.nn.Parameter(torch.ones(3))]
    saved = torch.optim.Adam(weights, foreach=saved_choice)
    weights[0].grad = torch.ones(3)
    saved.step()
    save_optimizer_state(saved, tmp_path)
    resumed = torch.optim.Adam(weights)
    use_multi_tensor_kernels(resumed)  # whatever the new run chose
    match_saved_kernels(resumed, tmp_path)
    load_optimizer_state(resumed, tmp_path)
    assert torch.equal(resumed.state_dict()["state"][0]["exp_avg"], saved.state_dict()["state"][0]["exp_avg"])
    use_multi_tensor_kernels(resumed)  # as the loop does
    assert resumed.param_groups[0]["foreach"] is True
