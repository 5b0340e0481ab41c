"""The palr policy type: Past Action Leakage Regularisation (PALR)."""

from ...common.method_registry import MethodInfo, register_method
from .configuration_palr import PALRConfig

__all__ = ["PALRConfig", "METHOD"]

METHOD = register_method(
    MethodInfo(
        policy_type="palr",
        config_class=PALRConfig,
        summary=(
            "**PALR** (Seo et al., NeurIPS 2023): BC-OH regularised with HSCIC so that the history "
            "embedding is conditionally independent of the previous action given the current action."
        ),
        citation=(
            "@inproceedings{seo2023regularized,\n"
            "  title = {Regularized Behavior Cloning for Blocking the Leakage of Past Action Information},\n"
            "  author = {Seo, Seokin and Hwang, HyeongJoo and Yang, Hongseok and Kim, Kee-Eung},\n"
            "  booktitle = {NeurIPS},\n"
            "  year = {2023}\n"
            "}"
        ),
    )
)
