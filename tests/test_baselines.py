"""Checks specific to each baseline method, each of which fails if the method is wired wrongly."""

from __future__ import annotations

import pytest
import torch
from primenet_test_utils import build_policy, history_dataset, train_steps, training_batch


@pytest.fixture()
def make(state_dataset):
    def _make(policy_type, **options):
        policy, preprocessor, _ = build_policy(state_dataset, policy_type, **options)
        batch = training_batch(history_dataset(state_dataset, policy.config), range(0, 80), preprocessor)
        return policy, batch

    return _make


def test_keyframe_upweights_exactly_the_largest_apm_errors(make):
    policy, batch = make("keyframe", keyframe_top_fraction=0.1, keyframe_weight=5.0)
    assert batch["action"].shape == (80, 10, 3)
    train_steps(policy, batch, steps=5)
    error = policy.apm_error(batch).detach()
    weights = policy.keyframe_weights(error)
    top = set(torch.topk(error, 8).indices.tolist())
    assert set(torch.nonzero(weights == 5.0).flatten().tolist()) == top
    assert torch.all(weights[[i for i in range(80) if i not in top]] == 1.0)
    # The loss really uses these weights: re-weighting changes the gradient of the BC part.
    loss_weighted, info = policy.forward(batch)
    expected = (
        weights * policy.bc_loss(policy.predict(*policy.split_batch(batch)), batch["action"][:, -1])
    ).mean()
    torch.testing.assert_close(loss_weighted, expected + policy.apm_error(batch).mean())


def _adversary_loss(policy, batch):
    with torch.no_grad():
        previous, current = policy.previous_and_current_actions(batch)
        _, hiddens = policy.network(policy.split_batch(batch)[0])
        return policy.adversary_loss(hiddens[-1], previous, current).mean().item()


def test_fca_adversary_learns_when_encoder_frozen_and_loses_when_encoder_fights(make):
    policy, batch = make("fca", adversary_weight=1.0)
    policy.train()
    adversary_opt = torch.optim.Adam(policy.adversary.parameters(), lr=3e-3)
    start = _adversary_loss(policy, batch)
    for _ in range(150):  # encoder frozen: only the adversary moves
        loss, _ = policy.forward(batch)
        adversary_opt.zero_grad()
        loss.backward()
        adversary_opt.step()
    trained = _adversary_loss(policy, batch)
    assert trained < 0.5 * start
    encoder_opt = torch.optim.Adam(policy.network.parameters(), lr=1e-3)
    for _ in range(100):  # adversary frozen: the encoder trains against it (gradient reversal)
        loss, _ = policy.forward(batch)
        encoder_opt.zero_grad()
        loss.backward()
        encoder_opt.step()
    assert _adversary_loss(policy, batch) > 1.5 * trained


def test_rap_output_is_previous_action_plus_residual(make):
    policy, batch = make("rap")
    previous, current = policy.previous_and_current_actions(batch)
    residual, _ = policy.residual_and_embedding(policy.split_batch(batch)[0])
    torch.testing.assert_close(policy.residual_action(batch), previous + residual)
    train_steps(policy, batch, steps=150)
    with torch.no_grad():
        estimate_error = (policy.residual_action(batch) - current).pow(2).mean()
    copy_error = (previous - current).pow(2).mean()
    assert estimate_error < 0.5 * copy_error  # the residual carries the change, not the last action


def test_rap_frame_module_does_not_train_the_history_module(make):
    policy, batch = make("rap")
    history, key = policy.split_batch(batch)
    policy.zero_grad()
    _, current = policy.previous_and_current_actions(batch)
    policy.bc_loss(policy.predict(history, key), current).mean().backward()
    assert all(p.grad is None or torch.count_nonzero(p.grad) == 0 for p in policy.history_module.parameters())


def test_history_dropout_only_in_training_mode(make):
    policy, batch = make("history_dropout", history_dropout_p=0.5)
    history, key = policy.split_batch(batch)
    policy.eval()
    with torch.no_grad():
        a, b = policy.predict(history, key), policy.predict(history, key)
        plain = policy.network(history)[0]
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    torch.testing.assert_close(a, plain, rtol=0, atol=0)
    policy.train()
    dropped = policy.drop_history(history)["observation.state"]
    original = history["observation.state"]
    torch.testing.assert_close(dropped[:, -1], original[:, -1], rtol=0, atol=0)  # the current frame is kept
    zeroed = (dropped[:, 0] == 0) & (original[:, 0] != 0)
    assert 0.3 < zeroed.float().mean() < 0.7
    with torch.no_grad():
        assert not torch.equal(policy.predict(history, key), policy.predict(history, key))


def test_hscic_separates_conditional_dependence_from_independence():
    from lerobot_primenet.common.kernels import hscic

    generator = torch.Generator().manual_seed(0)
    z = torch.randn(256, 1, generator=generator)
    y = z + 0.3 * torch.randn(256, 1, generator=generator)
    x_independent = z + 0.3 * torch.randn(256, 1, generator=generator)
    dependent, independent = hscic(y.clone(), y, z), hscic(x_independent, y, z)
    assert dependent > 2 * independent > 0


def test_palr_regulariser_is_in_the_loss(make):
    policy, batch = make("palr", hscic_weight=0.0)
    loss0, info = policy.forward(batch)
    policy.config.hscic_weight = 10.0
    loss10, _ = policy.forward(batch)
    torch.testing.assert_close(loss10 - loss0, torch.tensor(10.0 * info["hscic"]), rtol=1e-4, atol=1e-5)
    assert info["hscic"] > 0


def test_methods_needing_previous_actions_reject_batches_without_them(state_dataset):
    policy, preprocessor, _ = build_policy(state_dataset, "fca")
    batch = training_batch(history_dataset(state_dataset, 2), range(4), preprocessor)
    with pytest.raises(ValueError, match="needs the previous action"):
        policy.forward(batch)
