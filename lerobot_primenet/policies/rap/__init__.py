"""The rap policy type: Residual Action Prediction (RAP)."""

from ...common.method_registry import MethodInfo, register_method
from .configuration_rap import RAPConfig

__all__ = ["RAPConfig", "METHOD"]

METHOD = register_method(
    MethodInfo(
        policy_type="rap",
        config_class=RAPConfig,
        summary=(
            "**Residual Action Prediction** (Chuang et al., ECCV 2022): the history predicts the action "
            "residual; a single-frame branch predicts the action from the current frame and the "
            "detached history embedding."
        ),
        citation=(
            "@inproceedings{chuang2022resolving,\n"
            "  title = {Resolving Copycat Problems in Visual Imitation Learning via Residual Action Prediction},\n"
            "  author = {Chuang, Chia-Chi and Yang, Donglin and Wen, Chuan and Gao, Yang},\n"
            "  booktitle = {ECCV},\n"
            "  year = {2022}\n"
            "}"
        ),
    )
)
