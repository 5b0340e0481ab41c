"""The keyframe policy type: KeyFrame."""

from ...common.method_registry import MethodInfo, register_method
from .configuration_keyframe import KeyFrameConfig

__all__ = ["KeyFrameConfig", "METHOD"]

METHOD = register_method(
    MethodInfo(
        policy_type="keyframe",
        config_class=KeyFrameConfig,
        summary=(
            "**KeyFrame** (Wen et al., ICML 2021): BC-OH that up-weights action change points, found as "
            "the samples an action-prediction module predicts worst."
        ),
        citation=(
            "@inproceedings{wen2021keyframe,\n"
            "  title = {Keyframe-Focused Visual Imitation Learning},\n"
            "  author = {Wen, Chuan and Lin, Jierui and Qian, Jianing and Gao, Yang and Jayaraman, Dinesh},\n"
            "  booktitle = {ICML},\n"
            "  year = {2021}\n"
            "}"
        ),
    )
)
