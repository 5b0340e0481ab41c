"""The history_dropout policy type: History-dropout."""

from ...common.method_registry import MethodInfo, register_method
from .configuration_history_dropout import HistoryDropoutConfig

__all__ = ["HistoryDropoutConfig", "METHOD"]

METHOD = register_method(
    MethodInfo(
        policy_type="history_dropout",
        config_class=HistoryDropoutConfig,
        summary=(
            "**History-dropout** (Bansal et al., ChauffeurNet): BC-OH with dropout on the historical frames."
        ),
        citation=(
            "@inproceedings{bansal2019chauffeurnet,\n"
            "  title = {ChauffeurNet: Learning to Drive by Imitating the Best and Synthesizing the Worst},\n"
            "  author = {Bansal, Mayank and Krizhevsky, Alex and Ogale, Abhijit},\n"
            "  booktitle = {Robotics: Science and Systems (RSS)},\n"
            "  year = {2019}\n"
            "}"
        ),
    )
)
