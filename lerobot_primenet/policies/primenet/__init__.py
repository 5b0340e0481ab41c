"""The primenet policy type: PrimeNet (Wen et al., ICML 2022)."""

from ...common.method_registry import MethodInfo, register_method
from .configuration_primenet import PrimeNetConfig

__all__ = ["METHOD", "PRIMENET_CITATION", "PrimeNetConfig"]

PRIMENET_CITATION = """@inproceedings{wen2022fighting,
  title     = {Fighting Fire with Fire: Avoiding {DNN} Shortcuts through Priming},
  author    = {Wen, Chuan and Qian, Jianing and Lin, Jierui and Teng, Jiaye and Jayaraman, Dinesh and Gao, Yang},
  booktitle = {Proceedings of the 39th International Conference on Machine Learning (ICML)},
  series    = {Proceedings of Machine Learning Research},
  volume    = {162},
  pages     = {23723--23750},
  year      = {2022}
}"""

METHOD = register_method(
    MethodInfo(
        policy_type="primenet",
        config_class=PrimeNetConfig,
        summary=(
            "**PrimeNet** (Wen et al., ICML 2022) avoids the *copycat* shortcut of behavioral cloning from "
            "observation histories, where the policy infers and repeats the previous action. A priming "
            "module g predicts a coarse action zeta = g(k(x)) from the key input k(x) (the most recent "
            "frame); the main module f sees the full history x plus stop-gradient(zeta) and predicts the "
            "action (zeta joins f's own action output on state inputs, its last hidden features with a "
            "camera). Both are trained jointly with the BC loss on both outputs."
        ),
        citation=PRIMENET_CITATION,
    )
)
