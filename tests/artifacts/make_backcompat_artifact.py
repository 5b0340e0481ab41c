"""Write the backward-compatibility artifact: a small PrimeNet checkpoint plus fixed inputs and the
actions it gave when it was made. Run once per released format (never by the tests, which only read it):

    python tests/artifacts/make_backcompat_artifact.py tests/artifacts/primenet_v0_1_0
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import torch
from safetensors.torch import save_file

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from conftest import make_dataset  # noqa: E402
from primenet_test_utils import build_policy, history_dataset, train_steps, training_batch  # noqa: E402


def main(out: Path) -> None:
    if out.exists():
        raise FileExistsError(f"{out} exists; a released artifact is never overwritten.")
    torch.manual_seed(0)
    dataset = make_dataset(Path(tempfile.mkdtemp()) / "ds", n_episodes=2, episode_length=20)
    policy, preprocessor, postprocessor = build_policy(dataset, hidden_dims=[32, 32], n_obs_steps=3)
    batch = training_batch(history_dataset(dataset, policy.config), range(32), preprocessor)
    train_steps(policy, batch, steps=20)
    policy.save_pretrained(out)
    preprocessor.save_pretrained(out)
    postprocessor.save_pretrained(out)
    policy.eval()
    policy.reset()
    inputs = torch.stack([dataset[i]["observation.state"] for i in range(6)])  # one episode's first frames
    actions = torch.cat(
        [postprocessor(policy.select_action(preprocessor({"observation.state": x}))) for x in inputs]
    )
    save_file({"observation.state": inputs, "action": actions}, str(out / "expected_io.safetensors"))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
