"""Push an existing checkpoint of any plugin policy to the Hugging Face Hub, with its model card.

    python -m lerobot_primenet.hub.push outputs/run/checkpoints/last/pretrained_model --repo-id user/name \\
        [--eval-info outputs/eval/eval_info.json] [--private]

Uploads what ``lerobot-train --policy.push_to_hub=true`` uploads at the end of training: config,
weights, both processors (JSON + state files), the train config, and a README.md model card that names
the plugin, the method's citation and, with ``--eval-info``, the evaluation metrics.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", type=Path, help="a pretrained_model folder")
    parser.add_argument("--repo-id", required=True, help="<user>/<name> on the Hub")
    parser.add_argument("--eval-info", type=Path, default=None, help="a lerobot-eval eval_info.json")
    parser.add_argument("--private", action="store_true")
    args = parser.parse_args(argv)
    eval_info = json.loads(args.eval_info.read_text()) if args.eval_info else None
    print(push_checkpoint(args.checkpoint, args.repo_id, eval_info, private=args.private or None))


if __name__ == "__main__":
    main()
