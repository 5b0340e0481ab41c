"""The fca policy type: Fighting Copycat Agents (FCA)."""

from ...common.method_registry import MethodInfo, register_method
from .configuration_fca import FCAConfig

__all__ = ["FCAConfig", "METHOD"]

METHOD = register_method(
    MethodInfo(
        policy_type="fca",
        config_class=FCAConfig,
        summary=(
            "**Fighting Copycat Agents** (Wen et al., NeurIPS 2020): adversarial removal of "
            "previous-action information from the history embedding."
        ),
        citation=(
            "@inproceedings{wen2020fighting,\n"
            "  title = {Fighting Copycat Agents in Behavioral Cloning from Observation Histories},\n"
            "  author = {Wen, Chuan and Lin, Jierui and Darrell, Trevor and Jayaraman, Dinesh and Gao, Yang},\n"
            "  booktitle = {NeurIPS},\n"
            "  year = {2020}\n"
            "}"
        ),
    )
)
