"""Checkpoints people already pushed keep loading: the committed v0.1.0 PrimeNet artifact must load
(policy and processors, by LeRobot's own factories) and give the actions recorded when it was made."""

from __future__ import annotations

from pathlib import Path

import torch
from safetensors.torch import load_file

ARTIFACT = Path(__file__).parent / "artifacts" / "primenet_v0_1_0"


def test_v0_1_0_checkpoint_loads_and_reproduces_its_outputs():
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies import get_policy_class, make_pre_post_processors

    import lerobot_primenet  # noqa: F401

    config = PreTrainedConfig.from_pretrained(ARTIFACT)
    assert config.type == "primenet" and config.n_obs_steps == 3
    policy = get_policy_class(config.type).from_pretrained(ARTIFACT)
    preprocessor, postprocessor = make_pre_post_processors(config, pretrained_path=str(ARTIFACT))
    expected = load_file(ARTIFACT / "expected_io.safetensors")
    policy.eval()
    policy.reset()
    actions = torch.cat(
        [
            postprocessor(policy.select_action(preprocessor({"observation.state": x})))
            for x in expected["observation.state"]
        ]
    )
    torch.testing.assert_close(actions, expected["action"], rtol=0, atol=1e-6)
