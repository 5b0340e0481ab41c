"""The model sees identical inputs at training time (LeRobotDataset history windows through the
preprocessor) and at lerobot-eval time (one frame at a time through the preprocessor and the policy's
history queue), including the padded first steps of an episode."""

from __future__ import annotations

import pytest
import torch
from primenet_test_utils import build_policy, history_dataset, training_batch


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    from lerobot_primenet.datasets import record_dataset
    from lerobot_primenet.envs import MujocoPOMDPEnv

    env_cfg = MujocoPOMDPEnv(task="Hopper-v5", episode_length=12)
    return record_dataset(env_cfg, None, "test/parity", tmp_path_factory.mktemp("rec") / "ds", 36, seed=3)


def capture_model_inputs(policy):
    """Wrap policy.model.forward to record the (history, key) windows it receives."""
    calls = []
    original = policy.model.forward

    def recording_forward(history, key, **kwargs):
        calls.append(({k: v.clone() for k, v in history.items()}, {k: v.clone() for k, v in key.items()}))
        return original(history, key, **kwargs)

    policy.model.forward = recording_forward
    return calls


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"n_obs_steps": 4, "key_input": "last_k_frames", "key_frames": 2},
        {"n_obs_steps": 3, "main_input": "key"},
    ],
    ids=["default", "T4-k2", "T3-key-both"],
)
def test_select_action_sees_the_training_windows(recorded, options):
    policy, preprocessor, _ = build_policy(recorded, **options)
    policy.eval()
    data = history_dataset(recorded, policy.config.n_obs_steps)
    episode = 1  # not the first: the windows must not leak across the episode boundary
    start = int(recorded.meta.episodes["dataset_from_index"][episode])
    stop = int(recorded.meta.episodes["dataset_to_index"][episode])
    assert stop - start == 12

    calls = capture_model_inputs(policy)
    policy.reset()
    eval_actions = []
    for index in range(start, stop):
        frame = {
            "observation.state": recorded[index]["observation.state"]
        }  # one unbatched frame, as from the env
        eval_actions.append(policy.select_action(preprocessor(frame)))
    assert len(calls) == stop - start

    batch = training_batch(data, range(start, stop), preprocessor)
    assert bool(batch["observation.state_is_pad"][0, :-1].all()) or policy.config.n_obs_steps == 1
    for t, (history, key) in enumerate(calls):
        torch.testing.assert_close(
            history["observation.state"][0], batch["observation.state"][t], rtol=0, atol=0
        )
        torch.testing.assert_close(
            key["observation.state"][0], batch["key_input.observation.state"][t], rtol=0, atol=0
        )
    # The padded first step is n_obs_steps copies of the episode's first frame, as LeRobotDataset pads.
    first = calls[0][0]["observation.state"][0]
    assert torch.equal(first, first[-1:].expand_as(first))
    # And the policy's actions equal those computed on the training batch.
    with torch.no_grad():
        train_actions, _, _ = policy.model(*policy.split_batch(batch))
    torch.testing.assert_close(torch.cat(eval_actions), train_actions, rtol=0, atol=1e-6)


def test_reset_clears_the_history(recorded):
    policy, preprocessor, _ = build_policy(recorded, n_obs_steps=3)
    policy.eval()
    calls = capture_model_inputs(policy)
    frames = [preprocessor({"observation.state": recorded[i]["observation.state"]}) for i in range(5)]
    for f in frames[:3]:
        policy.select_action(f)
    policy.reset()
    policy.select_action(frames[4])
    last = calls[-1][0]["observation.state"][0]
    assert torch.equal(last, frames[4]["observation.state"][0].expand_as(last))
