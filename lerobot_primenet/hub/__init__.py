"""Hugging Face Hub support: offline model cards and pushing existing checkpoints."""
