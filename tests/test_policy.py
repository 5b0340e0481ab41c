"""PrimeNet policy: every config option trains, stop-gradient, save/load, clear errors."""

from __future__ import annotations

import pytest
import torch
from primenet_test_utils import build_policy, history_dataset, train_steps, training_batch

OPTIONS = [
    {},
    {"key_input": "last_k_frames", "key_frames": 2, "n_obs_steps": 3},
    {"priming_input": "history"},
    {"main_input": "key"},
    {"fusion": "middle"},
    {"fusion": "early"},
    {"zeta_source": "early_feature"},
    {"zeta_source": "late_feature"},
    {"stop_gradient": False},
    {"training_mode": "two_stage", "two_stage_priming_steps": 1},
    {"priming_loss_weight": 0.0},
    {"loss": "l1"},
    {"hidden_dims": [64, 32, 16]},
    {"n_obs_steps": 1},
    {"share_encoder": True},
    {"share_encoder": True, "key_input": "last_k_frames", "key_frames": 2, "n_obs_steps": 3},
    {"zeta_activation": "relu"},
    {"residual": True},
    {"residual": True, "fusion": "late", "stop_gradient": False},
    {"inference": "priming"},
]


@pytest.mark.parametrize(
    "options", OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()) or "default"
)
def test_every_option_trains_one_step(state_dataset, options):
    policy, preprocessor, _ = build_policy(state_dataset, **options)
    data = history_dataset(state_dataset, policy.config.n_obs_steps)
    batch = training_batch(data, range(0, 16), preprocessor)
    before = [p.detach().clone() for p in policy.parameters()]
    losses = train_steps(policy, batch, steps=1)
    assert all(torch.isfinite(torch.tensor(losses)))
    assert any(not torch.equal(b, p) for b, p in zip(before, policy.parameters(), strict=True))
    policy.eval()
    policy.reset()
    frame = {"observation.state": batch["observation.state"][:2, -1]}
    assert policy.select_action(frame).shape == (2, 3)


@pytest.mark.parametrize("fusion", ["late", "middle", "early"])
def test_image_and_state_inputs(image_dataset, fusion):
    policy, preprocessor, _ = build_policy(image_dataset, fusion=fusion, image_feature_dim=32)
    data = history_dataset(image_dataset, policy.config.n_obs_steps)
    batch = training_batch(data, range(8), preprocessor)
    assert batch["observation.image"].shape == (8, 2, 3, 40, 40)
    assert batch["key_input.observation.image"].shape == (8, 1, 3, 40, 40)
    losses = train_steps(policy, batch, steps=3)
    assert losses[-1] < losses[0]


def test_image_only_input(tmp_path):
    from conftest import make_dataset

    dataset = make_dataset(tmp_path / "img_only", image_shape=(40, 40, 3), with_state=False, n_episodes=1)
    policy, preprocessor, _ = build_policy(dataset, image_feature_dim=16)
    assert list(policy.config.observation_features) == ["observation.image"]
    batch = training_batch(history_dataset(dataset, 2), range(4), preprocessor)
    train_steps(policy, batch, steps=1)


def test_training_reduces_loss_of_both_modules(state_dataset):
    policy, preprocessor, _ = build_policy(state_dataset)
    batch = training_batch(history_dataset(state_dataset, 2), range(64), preprocessor)
    policy.train()
    _, first = policy.forward(batch)
    train_steps(policy, batch, steps=60)
    _, last = policy.forward(batch)
    assert last["main_loss"] < 0.5 * first["main_loss"]
    assert last["priming_loss"] < 0.5 * first["priming_loss"]


def _priming_grads_after_main_loss(policy, batch):
    history, key = policy.split_batch(batch)
    policy.zero_grad()
    action, _, _ = policy.model(history, key)
    torch.nn.functional.mse_loss(action, batch["action"]).backward()
    return [p.grad for p in policy.model.priming.parameters()]


@pytest.mark.parametrize("zeta_source", ["output", "late_feature"])
def test_stop_gradient_stops_main_loss_reaching_priming_module(state_dataset, zeta_source):
    data = history_dataset(state_dataset, 2)
    policy, preprocessor, _ = build_policy(state_dataset, stop_gradient=True, zeta_source=zeta_source)
    grads = _priming_grads_after_main_loss(policy, training_batch(data, range(16), preprocessor))
    assert all(g is None or torch.count_nonzero(g) == 0 for g in grads)

    policy, preprocessor, _ = build_policy(state_dataset, stop_gradient=False, zeta_source=zeta_source)
    grads = _priming_grads_after_main_loss(policy, training_batch(data, range(16), preprocessor))
    assert any(g is not None and torch.count_nonzero(g) > 0 for g in grads)


def test_two_stage_training_switches_after_priming_steps(state_dataset):
    policy, preprocessor, _ = build_policy(
        state_dataset, training_mode="two_stage", two_stage_priming_steps=2
    )
    batch = training_batch(history_dataset(state_dataset, 2), range(16), preprocessor)
    main_before = [p.detach().clone() for p in policy.model.main.parameters()]
    train_steps(policy, batch, steps=2)  # stage 1: only g moves
    assert all(torch.equal(b, p) for b, p in zip(main_before, policy.model.main.parameters(), strict=True))
    assert not policy.in_priming_stage()
    priming_before = [p.detach().clone() for p in policy.model.priming.parameters()]
    train_steps(policy, batch, steps=2)  # stage 2: g frozen, f moves
    assert all(
        torch.equal(b, p) for b, p in zip(priming_before, policy.model.priming.parameters(), strict=True)
    )
    assert any(
        not torch.equal(b, p) for b, p in zip(main_before, policy.model.main.parameters(), strict=True)
    )


def test_save_load_round_trip_gives_identical_actions(state_dataset, tmp_path):
    from lerobot.configs import PreTrainedConfig

    from lerobot_primenet.policies.primenet.modeling_primenet import PrimeNetPolicy

    policy, preprocessor, _ = build_policy(
        state_dataset, fusion="middle", key_input="last_k_frames", key_frames=2, n_obs_steps=3
    )
    batch = training_batch(history_dataset(state_dataset, 3), range(16), preprocessor)
    train_steps(policy, batch, steps=3)
    policy.save_pretrained(tmp_path / "ckpt")
    loaded = PrimeNetPolicy.from_pretrained(tmp_path / "ckpt")
    assert PreTrainedConfig.from_pretrained(tmp_path / "ckpt") == policy.config
    assert int(loaded.num_train_steps) == 3
    policy.eval()
    for p in (policy, loaded):
        p.reset()
    frames = batch["observation.state"][:4]
    for t in range(3):
        obs = {"observation.state": frames[:, t]}
        torch.testing.assert_close(policy.select_action(obs), loaded.select_action(obs), rtol=0, atol=0)


def test_processors_round_trip_with_registered_step(state_dataset, tmp_path):
    import json

    from lerobot.policies import make_pre_post_processors

    policy, preprocessor, postprocessor = build_policy(state_dataset)
    preprocessor.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "policy_preprocessor.json").read_text())
    step = next(s for s in saved["steps"] if s.get("registry_name") == "primenet_key_input")
    assert step["config"] == {
        "n_obs_steps": 2,
        "key_frame_indices": [1],
        "feature_shapes": {"observation.state": [11]},
    }
    postprocessor.save_pretrained(tmp_path)
    pre2, _ = make_pre_post_processors(policy.config, pretrained_path=str(tmp_path))
    batch = history_dataset(state_dataset, 2)[5]
    from torch.utils.data import default_collate

    a, b = preprocessor(default_collate([batch])), pre2(default_collate([batch]))
    torch.testing.assert_close(a["key_input.observation.state"], b["key_input.observation.state"])


# --- clear errors ---------------------------------------------------------------------------------
def test_dataset_without_observation_state_is_rejected(tmp_path):
    from conftest import make_dataset

    dataset = make_dataset(tmp_path / "nostate", with_state=False, n_episodes=1, episode_length=5)
    with pytest.raises(ValueError, match=r"observation\.state.*observation\.velocity"):
        build_policy(dataset)


def test_history_of_one_with_history_based_key_input_is_rejected():
    from lerobot_primenet import PrimeNetConfig

    with pytest.raises(ValueError, match="key_frames < n_obs_steps"):
        PrimeNetConfig(n_obs_steps=1, key_input="last_k_frames", key_frames=1, device="cpu")


@pytest.mark.parametrize(
    "field,value",
    [("fusion", "sideways"), ("key_input", "first_frame"), ("loss", "huber"), ("zeta_source", "x")],
)
def test_unknown_option_value_is_rejected(field, value):
    from lerobot_primenet import PrimeNetConfig

    with pytest.raises(ValueError, match=rf"Unknown value '{value}' for `{field}`"):
        PrimeNetConfig(device="cpu", **{field: value})


def test_wrong_feature_shape_at_inference(state_dataset):
    policy, preprocessor, _ = build_policy(state_dataset)
    policy.eval()
    with pytest.raises(ValueError, match=r"`observation.state` has shape \(1, 12\)"):
        preprocessor({"observation.state": torch.zeros(1, 12)})
    with pytest.raises(ValueError, match=r"`observation.state` has shape \(1, 12\) at inference"):
        policy.select_action({"observation.state": torch.zeros(1, 12)})
    with pytest.raises(KeyError, match="`observation.state` is missing"):
        policy.select_action({"observation.image": torch.zeros(1, 3, 8, 8)})


def test_history_length_mismatch_is_rejected(state_dataset):
    _, preprocessor, _ = build_policy(state_dataset, n_obs_steps=3)
    batch = training_batch(history_dataset(state_dataset, 2), range(4), lambda b: b)
    with pytest.raises(ValueError, match="history of 2 frames.*n_obs_steps=3"):
        preprocessor(batch)


def test_batch_that_skipped_the_preprocessor_is_rejected(state_dataset):
    policy, _, _ = build_policy(state_dataset)
    batch = training_batch(history_dataset(state_dataset, 2), range(4), lambda b: b)
    with pytest.raises(KeyError, match="must go through the policy.s preprocessor"):
        policy.forward(batch)


@pytest.mark.parametrize("policy_type", ["primenet", "bc"])
def test_resnet_image_backbone_trains(image_dataset, policy_type):
    policy, preprocessor, _ = build_policy(
        image_dataset, policy_type, image_backbone="resnet18", image_feature_dim=32
    )
    batch = training_batch(history_dataset(image_dataset, 2), range(4), preprocessor)
    losses = train_steps(policy, batch, steps=2)
    assert all(torch.isfinite(torch.tensor(losses)))
    in_channels = sorted(
        m.net.conv1.in_channels for m in policy.modules() if type(m).__name__ == "ResNetEncoder"
    )
    # the history network sees two stacked RGB frames; PrimeNet's priming module only the current one
    assert in_channels == ([3, 6] if policy_type == "primenet" else [6])


def test_pretrained_weights_need_a_resnet():
    from lerobot_primenet import PrimeNetConfig

    with pytest.raises(ValueError, match="needs image_backbone=resnet18"):
        PrimeNetConfig(device="cpu", pretrained_backbone_weights="ResNet18_Weights.IMAGENET1K_V1")
