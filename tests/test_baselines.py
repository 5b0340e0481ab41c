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


def _preset_optimizer(policy):
    """The optimizer lerobot-train builds: the policy's preset over its ``get_optim_params()``."""
    return policy.config.get_optimizer_preset().build(policy.get_optim_params())


def _step(policy, optimizer, batch) -> dict:
    loss, info = policy.forward(batch)
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return info


def _snapshot(module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def _changed(module, snapshot) -> list[bool]:
    return [not torch.equal(p, q) for p, q in zip(module.parameters(), snapshot, strict=True)]


def _ids(params) -> set[int]:
    return {id(p) for p in params}


def test_keyframe_pretrains_only_the_apm_then_freezes_it(make):
    torch.manual_seed(0)
    policy, batch = make("keyframe", apm_pretrain_steps=5)
    assert batch["action"].shape == (80, 10, 3)  # a_{t-9}, ..., a_{t-1}, a_t
    policy.train()
    optimizer = _preset_optimizer(policy)
    main, apm = optimizer.param_groups
    assert apm["lr"] == 1e-3 and apm["betas"] == (0.9, 0.999)
    assert _ids(apm["params"]) == _ids(policy.apm.parameters())
    assert _ids(main["params"]) == _ids(policy.network.parameters())

    network, apm_before = _snapshot(policy.network), _snapshot(policy.apm)
    for _ in range(5):
        assert _step(policy, optimizer, batch)["apm_pretraining"] == 1.0
    assert not any(_changed(policy.network, network))
    assert all(_changed(policy.apm, apm_before))
    assert int(policy.num_train_steps) == 5 and not policy.in_apm_pretraining()
    assert int(policy.apm_errors_seen) == 0

    network, apm_before = _snapshot(policy.network), _snapshot(policy.apm)
    for _ in range(3):
        assert _step(policy, optimizer, batch)["apm_pretraining"] == 0.0
    assert not any(_changed(policy.apm, apm_before))
    assert all(_changed(policy.network, network))
    assert all(p.grad is None and not p.requires_grad for p in policy.apm.parameters())
    assert int(policy.apm_errors_seen) == 3 * 80  # every training batch's errors were offered


def test_keyframe_threshold_is_the_quantile_of_the_errors_seen(make):
    torch.manual_seed(0)
    policy, _ = make("keyframe", keyframe_top_fraction=0.2, keyframe_reservoir_size=1000)
    errors = torch.rand(600)  # fewer than the reservoir holds: it keeps them all
    for chunk in errors.split(64):
        policy.add_to_reservoir(chunk)
    assert int(policy.apm_errors_seen) == 600
    torch.testing.assert_close(policy.apm_error_reservoir[:600].sort().values, errors.sort().values)
    torch.testing.assert_close(policy.keyframe_threshold(), torch.quantile(errors, 0.8))

    # Past its capacity the reservoir stays a uniform sample of the stream, without repeats.
    policy.apm_error_reservoir.zero_()
    policy.apm_errors_seen.zero_()
    stream = torch.rand(20_000)
    for chunk in stream.split(64):
        policy.add_to_reservoir(chunk)
    kept = policy.apm_error_reservoir
    assert int(policy.apm_errors_seen) == 20_000
    assert kept.unique().numel() == 1000 and torch.isin(kept, stream).all()
    assert abs(policy.keyframe_threshold().item() - torch.quantile(stream, 0.8).item()) < 0.05
    assert abs(kept.mean().item() - 0.5) < 0.05


def test_keyframe_weights_the_samples_above_the_dataset_threshold(make):
    torch.manual_seed(0)
    policy, batch = make("keyframe", apm_pretrain_steps=0, keyframe_weight=5.0)
    with torch.no_grad():
        error = policy.apm_error(batch)
    # A dataset-level threshold from other samples than the batch's: the first 40 errors.
    policy.add_to_reservoir(error[:40])
    threshold = torch.quantile(error[:40], 0.9)
    expected_weights = torch.where(error > threshold, 5.0, 1.0)
    assert 0 < int((expected_weights == 5.0).sum()) < 80
    torch.testing.assert_close(policy.keyframe_weights(error, policy.keyframe_threshold()), expected_weights)

    policy.eval()
    with torch.no_grad():
        per_sample, _ = policy.forward(batch, reduction="none")
        loss, info = policy.forward(batch)
        bc = policy.bc_loss(policy.predict(*policy.split_batch(batch)), batch["action"][:, -1])
    torch.testing.assert_close(per_sample, expected_weights * bc)
    torch.testing.assert_close(loss, (expected_weights * bc).mean())
    assert info["keyframe_threshold"] == pytest.approx(threshold.item())
    assert int(policy.apm_errors_seen) == 40  # evaluation forwards do not feed the reservoir

    policy.train()
    policy.forward(batch)
    assert int(policy.apm_errors_seen) == 40 + 80


def test_keyframe_phase_and_reservoir_survive_checkpoints_and_old_checkpoints_load(make, tmp_path):
    from lerobot_primenet.policies.keyframe.modeling_keyframe import KeyFramePolicy

    torch.manual_seed(0)
    policy, batch = make("keyframe", apm_pretrain_steps=2)
    policy.train()
    optimizer = _preset_optimizer(policy)
    for _ in range(4):
        _step(policy, optimizer, batch)
    policy.save_pretrained(tmp_path / "ckpt")
    loaded = KeyFramePolicy.from_pretrained(tmp_path / "ckpt")
    assert int(loaded.num_train_steps) == 4 and int(loaded.apm_errors_seen) == 2 * 80
    torch.testing.assert_close(loaded.apm_error_reservoir, policy.apm_error_reservoir, rtol=0, atol=0)
    torch.testing.assert_close(loaded.keyframe_threshold(), policy.keyframe_threshold())

    # A checkpoint from before the pre-training phase has none of these buffers; its APM was trained
    # jointly for the whole run, so it loads as pre-trained, with an empty reservoir.
    buffers = ("num_train_steps", "apm_error_reservoir", "apm_errors_seen")
    old_state = {k: v for k, v in policy.state_dict().items() if k not in buffers}
    old, _ = make("keyframe", apm_pretrain_steps=2)
    old.load_state_dict(old_state, strict=True)
    assert int(old.num_train_steps) == 2 and not old.in_apm_pretraining()
    assert int(old.apm_errors_seen) == 0


def _adversary_loss(policy, batch):
    with torch.no_grad():
        previous, current = policy.previous_and_current_actions(batch)
        _, hiddens = policy.network(policy.split_batch(batch)[0])
        return policy.adversary_loss(hiddens[-1], previous, current).mean().item()


def test_fca_defaults_and_param_groups_carry_the_adversary_optimiser(make):
    from lerobot_primenet.policies.fca import FCAConfig

    defaults = FCAConfig()
    assert defaults.adversary_weight == 1.0 and defaults.adversary_lr == 2e-4
    assert tuple(defaults.adversary_betas) == (0.5, 0.999)

    torch.manual_seed(0)
    policy, batch = make("fca", adversary_lr=4e-4, adversary_weight=2.0)
    optimizer = _preset_optimizer(policy)
    main, adversary = optimizer.param_groups
    assert adversary["lr"] == 4e-4 and adversary["betas"] == (0.5, 0.999)
    assert main["lr"] == policy.config.optimizer_lr and main["betas"] == tuple(policy.config.optimizer_betas)
    assert _ids(adversary["params"]) == _ids(policy.adversary.parameters())
    assert _ids(main["params"]) | _ids(adversary["params"]) == _ids(policy.parameters())
    assert not _ids(main["params"]) & _ids(adversary["params"])
    # One step of that optimizer moves both players.
    policy.train()
    network, adversary_before = _snapshot(policy.network), _snapshot(policy.adversary)
    _step(policy, optimizer, batch)
    assert all(_changed(policy.network, network)) and all(_changed(policy.adversary, adversary_before))


def test_fca_adversary_and_encoder_each_get_only_their_own_gradient(make):
    """Finite differences on a tiny batch: the adversary's gradient is that of its own loss L_D, with no
    part of the encoder's term; the encoder's is that of BC - weight * L_D (the reversed term)."""
    torch.manual_seed(0)
    weight = 2.0
    policy, batch = make("fca", adversary_weight=weight)
    policy.double().train()
    tiny = {k: v[:6].double() for k, v in batch.items() if torch.is_tensor(v) and v.is_floating_point()}
    policy.zero_grad()
    loss, _ = policy.forward(tiny)
    loss.backward()

    previous, current = policy.previous_and_current_actions(tiny)
    history = policy.split_batch(tiny)[0]

    def objectives() -> torch.Tensor:
        action, hiddens = policy.network(history)
        bc = policy.bc_loss(action, current).mean()
        return torch.stack([bc, policy.adversary_loss(hiddens[-1], previous, current).mean()])

    def central_difference(param, index, step=1e-6) -> torch.Tensor:
        with torch.no_grad():
            original = param[index].item()
            param[index] = original + step
            plus = objectives()
            param[index] = original - step
            minus = objectives()
            param[index] = original
        return (plus - minus) / (2 * step)

    def largest_gradients(param, count=3) -> list[tuple[int, ...]]:  # coordinates away from dead ReLUs
        flat = torch.topk(param.grad.abs().flatten(), count).indices
        return [tuple(int(i) for i in torch.unravel_index(k, param.shape)) for k in flat]

    encoder = policy.network.trunk[0][0].weight
    for index in largest_gradients(encoder):
        d_bc, d_adversary = central_difference(encoder, index)
        assert abs(d_adversary) > 1e-8  # the adversarial term does reach this weight
        torch.testing.assert_close(encoder.grad[index], d_bc - weight * d_adversary, rtol=1e-5, atol=1e-9)
    adversary = policy.adversary[0].weight
    for index in largest_gradients(adversary):
        d_bc, d_adversary = central_difference(adversary, index)
        assert d_bc == 0 and abs(d_adversary) > 1e-8
        # Its own loss only: the total loss's derivative here is (1 - weight) * d_adversary.
        torch.testing.assert_close(adversary.grad[index], d_adversary, rtol=1e-5, atol=1e-9)


def test_fca_adversary_learns_when_encoder_frozen_and_loses_when_encoder_fights(make):
    torch.manual_seed(0)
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
    for _ in range(100):  # adversary frozen: the encoder trains against it
        loss, _ = policy.forward(batch)
        encoder_opt.zero_grad()
        loss.backward()
        encoder_opt.step()
    assert _adversary_loss(policy, batch) > 1.5 * trained


@pytest.mark.parametrize(
    "policy_type,options,field",
    [
        ("fca", {"adversary_weight": -1.0}, "adversary_weight"),
        ("fca", {"adversary_lr": 0.0}, "adversary_lr"),
        ("fca", {"adversary_betas": (1.0, 0.999)}, "adversary_betas"),
        ("fca", {"adversary_hidden_dims": ()}, "adversary_hidden_dims"),
        ("keyframe", {"apm_pretrain_steps": -1}, "apm_pretrain_steps"),
        ("keyframe", {"apm_lr": -1e-3}, "apm_lr"),
        ("keyframe", {"apm_betas": (0.9,)}, "apm_betas"),
        ("keyframe", {"apm_stride": 0}, "apm_stride"),
        ("keyframe", {"keyframe_top_fraction": 0.0}, "keyframe_top_fraction"),
        ("keyframe", {"keyframe_weight": 0.0}, "keyframe_weight"),
        ("keyframe", {"keyframe_reservoir_size": 0}, "keyframe_reservoir_size"),
    ],
)
def test_baseline_options_are_validated(policy_type, options, field):
    from lerobot.policies import make_policy_config

    import lerobot_primenet  # noqa: F401

    with pytest.raises(ValueError, match=f"`{field}`"):
        make_policy_config(policy_type, device="cpu", push_to_hub=False, **options)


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
