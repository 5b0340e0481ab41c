"""Push an existing checkpoint of any plugin policy to the Hugging Face Hub, with its model card.

    primenet-push --checkpoint=outputs/run/checkpoints/last/pretrained_model --repo_id=user/name \\
        [--eval_info=outputs/eval/eval_info.json] [--private=true]

(``python -m lerobot_primenet.hub.push`` is the same command.)

Uploads what ``lerobot-train --policy.push_to_hub=true`` uploads at the end of training: config,
weights, both processors (JSON + state files), the train config, and a README.md model card that names
the plugin, the method's citation and, with ``--eval_info``, the evaluation metrics.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import draccus
from huggingface_hub import HfApi

UPLOAD_PATTERNS = ["*.safetensors", "*.json", "*.yaml", "*.md"]


def load_train_config(checkpoint: Path):
    """The TrainPipelineConfig saved next to the weights, or None."""
    if not (checkpoint / "train_config.json").exists():
        return None
    from lerobot.configs.train import TrainPipelineConfig

    return TrainPipelineConfig.from_pretrained(checkpoint)


def prepare_upload(checkpoint: str | Path, repo_id: str, folder: Path, eval_info: dict | None = None) -> Path:
    """Copy the checkpoint's files into ``folder`` and write the model card; returns the folder."""
    from lerobot.datasets import LeRobotDatasetMetadata
    from lerobot.policies import get_policy_class

    import lerobot_primenet  # noqa: F401  (registers the policy types)

    from ..common.model_card import build_model_card

    checkpoint = Path(checkpoint)
    config_file = checkpoint / "config.json"
    if not config_file.exists():
        raise FileNotFoundError(f"{checkpoint} is not a policy checkpoint (no config.json).")
    policy_type = json.loads(config_file.read_text()).get("type")
    policy = get_policy_class(policy_type).from_pretrained(checkpoint)
    policy.config.repo_id = repo_id
    cfg = load_train_config(checkpoint)
    dataset_meta = None
    if cfg is not None and cfg.dataset.root and Path(cfg.dataset.root).exists():
        dataset_meta = LeRobotDatasetMetadata(cfg.dataset.repo_id, root=cfg.dataset.root)
    folder.mkdir(parents=True, exist_ok=True)
    for path in checkpoint.iterdir():
        if path.is_file() and any(path.match(p) for p in UPLOAD_PATTERNS) and path.name != "README.md":
            shutil.copy2(path, folder / path.name)
    card = build_model_card(
        policy, cfg.dataset.repo_id if cfg else None, cfg=cfg, dataset_meta=dataset_meta, eval_info=eval_info
    )
    card.save(str(folder / "README.md"))
    return folder


def push_checkpoint(
    checkpoint: str | Path, repo_id: str, eval_info: dict | None = None, private: bool | None = None
) -> str:
    """Upload a checkpoint folder with its card to ``repo_id``; returns the commit URL."""
    api = HfApi()
    repo_id = api.create_repo(repo_id=repo_id, private=private, exist_ok=True).repo_id
    with tempfile.TemporaryDirectory() as tmp:
        folder = prepare_upload(checkpoint, repo_id, Path(tmp) / "upload", eval_info)
        info = api.upload_folder(
            repo_id=repo_id,
            repo_type="model",
            folder_path=folder,
            commit_message="Upload policy, processors, train config and model card",
            allow_patterns=UPLOAD_PATTERNS,
        )
    return str(info.repo_url.url if hasattr(info, "repo_url") else info)


@dataclass
class PushConfig:
    """Which checkpoint goes to which Hub repository."""

    checkpoint: str = ""  # a pretrained_model folder
    repo_id: str = ""  # <user>/<name> on the Hub
    eval_info: str | None = None  # a lerobot-eval eval_info.json, for the card's metrics
    private: bool = False


def main(argv: list[str] | None = None) -> None:
    cfg = draccus.parse(PushConfig, args=argv)
    if not cfg.checkpoint or not cfg.repo_id:
        raise ValueError(
            "--checkpoint (a pretrained_model folder) and --repo_id (<user>/<name>) are required."
        )
    eval_info = json.loads(Path(cfg.eval_info).read_text()) if cfg.eval_info else None
    print(push_checkpoint(Path(cfg.checkpoint), cfg.repo_id, eval_info, private=cfg.private or None))


if __name__ == "__main__":
    main()
