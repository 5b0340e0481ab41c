"""The method registry: every policy type is known to LeRobot and to the plugin from one registration,
and a method defined in one module (tests/toy_method.py) trains, saves, reloads, acts and gets a model
card with nothing else changed."""

from __future__ import annotations

import pytest
import torch

from lerobot_primenet.common.method_registry import METHODS, MethodInfo, get_method, method_variants


@pytest.mark.parametrize("policy_type", sorted(METHODS))
def test_every_registered_method_resolves_through_lerobots_factories(policy_type):
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies import get_policy_class

    method = get_method(policy_type)
    assert PreTrainedConfig.get_known_choices()[policy_type] is method.config_class
    assert get_policy_class(policy_type).config_class is method.config_class
    assert method.summary and method.citation.startswith("@")


def test_unknown_method_names_the_known_ones():
    with pytest.raises(KeyError, match="known: .*primenet"):
        get_method("primenett")


def test_a_method_must_be_registered_with_lerobot_under_its_type():
    from lerobot_primenet.policies.bc import BCConfig

    with pytest.raises(ValueError, match="register_subclass\\('not_bc'\\)"):
        MethodInfo(policy_type="not_bc", config_class=BCConfig, summary="x", citation="@x")


@pytest.fixture
def toy_method():
    import toy_method

    yield toy_method
    METHODS.pop(toy_method.METHOD.policy_type, None)


def test_a_method_in_one_module_trains_with_fast_train_saves_reloads_and_has_a_card(
    toy_method, state_dataset, tmp_path
):
    from lerobot.policies import get_policy_class, make_policy_config, make_pre_post_processors
    from primenet_test_utils import fast_train_in_process

    from lerobot_primenet.common.model_card import build_model_card

    assert ("toy_mean_frame", {}) in method_variants()
    config = make_policy_config("toy_mean_frame", device="cpu", push_to_hub=False)
    result = fast_train_in_process(
        state_dataset.repo_id, state_dataset.root, config, tmp_path / "run", steps=12, batch_size=8
    )
    assert result["steps"] == 12 and torch.isfinite(torch.tensor(result["final_loss"]))

    checkpoint = tmp_path / "run/checkpoints/last/pretrained_model"
    policy = get_policy_class("toy_mean_frame").from_pretrained(checkpoint)
    assert type(policy) is toy_method.ToyMeanFramePolicy
    preprocessor, postprocessor = make_pre_post_processors(policy.config, pretrained_path=str(checkpoint))
    policy.eval()
    policy.reset()
    frame = preprocessor({"observation.state": state_dataset[0]["observation.state"]})
    action = postprocessor(policy.select_action(frame))
    assert action.shape == (1, 3) and torch.isfinite(action).all()

    card = str(build_model_card(policy, state_dataset.repo_id, dataset_meta=state_dataset.meta))
    assert "Toy mean-frame BC" in card and "toy2026mean" in card
