"""Every policy type of the plugin, through one parametrised test (Stable-Baselines3 style): builds
from its config with LeRobot's factories, trains a few steps, saves, reloads, and acts with the same
history semantics as PrimeNet."""

from __future__ import annotations

import pytest
import torch
from primenet_test_utils import build_policy, history_dataset, train_steps, training_batch

from lerobot_primenet.common.method_registry import method_variants
from lerobot_primenet.policies import METHODS

VARIANTS = method_variants()


@pytest.mark.parametrize("policy_type,options", VARIANTS, ids=[f"{t}{o or ''}" for t, o in VARIANTS])
def test_method_trains_saves_reloads_and_acts(state_dataset, tmp_path, policy_type, options):
    from lerobot.policies import get_policy_class

    policy, preprocessor, postprocessor = build_policy(state_dataset, policy_type, **options)
    data = history_dataset(state_dataset, policy.config)
    batch = training_batch(data, range(0, 64, 2), preprocessor)
    losses = train_steps(policy, batch, steps=20)
    assert losses[-1] < losses[0]

    policy.save_pretrained(tmp_path / "ckpt")
    loaded = get_policy_class(policy_type).from_pretrained(tmp_path / "ckpt")
    assert type(loaded) is type(policy) and loaded.config == policy.config
    policy.eval()
    for p in (policy, loaded):
        p.reset()
    # Same history semantics: at an episode start the queue is padded with the first frame, so the
    # first action equals the one predicted on a window made of copies of that frame.
    first = preprocessor({"observation.state": state_dataset[0]["observation.state"]})
    a_policy, a_loaded = policy.select_action(first), loaded.select_action(first)
    torch.testing.assert_close(a_policy, a_loaded, rtol=0, atol=0)
    window = first["observation.state"][:, None].expand(1, policy.config.n_obs_steps, -1)
    from lerobot_primenet.common.processor_history import add_key_input

    inputs = add_key_input(
        {"observation.state": window}, ["observation.state"], policy.config.key_frame_indices
    )
    with torch.no_grad():
        expected = policy.predict(*policy.split_batch(inputs))
    torch.testing.assert_close(a_policy, expected)
    assert postprocessor(a_policy).shape == (1, 3)


@pytest.mark.parametrize("policy_type", sorted(METHODS))
def test_policy_constructor_is_annotated_with_its_config_class(policy_type):
    """LeRobot tooling introspects ``__init__``'s ``config`` annotation; it must be the class, as for
    stock policies, not a string."""
    import inspect

    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies import get_policy_class

    cls = get_policy_class(policy_type)
    annotation = inspect.signature(cls.__init__).parameters["config"].annotation
    assert isinstance(annotation, type) and issubclass(annotation, PreTrainedConfig)
    assert annotation is cls.config_class
