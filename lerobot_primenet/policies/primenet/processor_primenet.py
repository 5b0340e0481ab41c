"""Pre/post-processors of the PrimeNet policy: the plugin's shared history pipeline.

Preprocessor: rename -> add batch dim -> observation check -> device -> normalize -> key input
(``primenet_key_input`` adds k(x) next to every history window; see
:mod:`lerobot_primenet.common.processor_history` for why the split lives there and how training and
evaluation inputs are kept identical). Postprocessor: unnormalize the action -> cpu.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from ...common.processor_history import make_history_pre_post_processors
from .configuration_primenet import PrimeNetConfig


def make_primenet_pre_post_processors(
    config: PrimeNetConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    return make_history_pre_post_processors(config, dataset_stats)
