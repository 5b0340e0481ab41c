"""Configuration of the PrimeNet policy (Wen et al., "Fighting Fire with Fire: Avoiding DNN Shortcuts
through Priming", ICML 2022).

PrimeNet has two modules trained jointly with the behavioral-cloning loss:

* the priming module ``g`` sees only the key input ``k(x)`` (by default the most recent frame ``x_t``)
  and predicts a coarse action ``zeta = g(k(x))``;
* the main module ``f`` sees the full observation history ``x`` plus ``stop_gradient(zeta)`` and
  predicts the final action ``f(x, zeta)``.

The loss is ``l(f(x, zeta), y) + priming_loss_weight * l(g(k(x)), y)``.

Every option the paper ablates (appendix D, table 5) is a config value here, so an ablation is a
``--policy.<field>=<value>`` flag, not a different policy.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import FeatureType, PreTrainedConfig

from ...common.configuration_history import HistoryBCConfig, check_choice

MODULE_INPUT_CHOICES = ("key", "history")
FUSION_CHOICES = ("auto", "output", "late", "middle", "early")
ZETA_CHOICES = ("output", "early_feature", "late_feature")
TRAINING_MODE_CHOICES = ("joint", "two_stage")
ZETA_ACTIVATION_CHOICES = ("none", "relu")
INFERENCE_CHOICES = ("main", "priming")
# fusion stages that leave the shared encoder and trunk free of zeta (`share_encoder`)
SHARED_ENCODER_FUSIONS = ("auto", "late", "output")


@PreTrainedConfig.register_subclass("primenet")
@dataclass
class PrimeNetConfig(HistoryBCConfig):
    """Configuration for :class:`~lerobot_primenet.modeling_primenet.PrimeNetPolicy`.

    History length, key input, loss, backbone sizes and the Adam preset are the fields every policy of
    the plugin shares (:class:`~lerobot_primenet.common.configuration_history.HistoryBCConfig`).
    """

    # --- Which module sees what ------------------------------------------------------------------
    # What the priming module g sees: "key" = k(x) (PrimeNet); "history" = x (the paper's
    # "No-Key-Input" ablation, g(x) and f(x, zeta)).
    priming_input: str = "key"
    # What the main module f sees: "history" = x (PrimeNet); "key" = k(x) (the paper's
    # "k(x)-for-Both-Modules" ablation).
    main_input: str = "history"

    # --- Priming variable and fusion -------------------------------------------------------------
    # What zeta is: "output" = g's action prediction (PrimeNet); "early_feature" / "late_feature" = g's
    # first / last hidden layer (the paper's "layer2" / "avg-pool as zeta" ablations).
    zeta_source: str = "output"
    # Where zeta enters f. "output": f is a complete MLP with an action-sized output f_out, and
    # [f_out, zeta] goes through one more fully-connected layer to the final action. This is our reading
    # of appendix G (MuJoCo): "we concatenate the output action from the priming module to the output
    # of main module, and input that to another fully-connected layer for the final output action";
    # "output of main module" is read as f's own action-sized output, so zeta is half of the last
    # layer's input. "late" = concatenated with f's last hidden features before the action head, the
    # CARLA architecture of appendix C ("the features of the penultimate FC layer of main module").
    # "middle" = concatenated with f's perception features (image encoder output and the flattened
    # state history), i.e. the input of f's MLP trunk; "early" = concatenated with the raw inputs
    # (broadcast as extra image channels, or appended to the state history when there is no camera).
    # Without images the perception features *are* the flattened state, so "middle" == "early" up to
    # where zeta sits in the input vector. "auto" (default) follows the paper per input type: "output"
    # for state-only inputs (appendix G), "late" when there is a camera (appendix C).
    fusion: str = "auto"
    # Detach zeta before it enters f, so the main loss cannot reach g and g stays a shortcut-free
    # coarse estimate (the paper's default; "w/o stop-gradient" is an ablation).
    stop_gradient: bool = True

    # --- The authors' released code (AlvinWen428/fighting-fire-with-fire, nico/models/resnet_primenet.py) --
    # That file (the NICO image-classification experiment; the CARLA and MuJoCo code was not released)
    # builds PrimeNet from one `feature_extractor` applied to the key input and to the full input, a
    # `coarse_classifier` (the prime) and a `refine_classifier` on [features(x), relu(prime)], with no
    # detach. `share_encoder` and `zeta_activation` below and `stop_gradient` above select each of those
    # choices; `primenet_authors_code` in configs/methods selects all three (and fusion="late").
    #
    # One encoder and trunk for g and f: g is its own linear head on the shared trunk's features of the
    # key input; f's head reads the same trunk's features of the history (with zeta, late or output
    # fusion only: the trunk must not need zeta). The shared encoder is built for the n_obs_steps-frame
    # stack, so the key frames go through it padded to the stack length by repeating the oldest key frame
    # at the front (the default key input, x_t alone, becomes x_t repeated: a stationary history, the
    # same padding LeRobotDataset gives an episode's first frame).
    share_encoder: bool = False
    # What zeta passes through before it enters f: "none" (the paper's equations) or "relu" (the
    # released code's `condition_activation` default). g's own loss is on the prime before it.
    zeta_activation: str = "none"

    # --- Residual priming (beyond the paper) -------------------------------------------------------
    # The final action is zeta + f(x, zeta), f's last layer initialised to zero: the prime is the answer
    # until the history earns a correction, so f cannot ignore zeta. Needs zeta_source="output"; with
    # stop_gradient the added zeta is detached too, so only g's own loss trains g. Unlike RAP (Chuang et
    # al., 2022; the `rap` policy), whose history module predicts the change from the *previous* action
    # a_{t-1} as an auxiliary target and hands its features to a single-frame policy, here the history
    # network's output is a correction to a *single-frame estimate of the current action* and it is the
    # policy's output itself: no previous action is a target or an input.
    residual: bool = False

    # --- Inference -------------------------------------------------------------------------------
    # Which module acts: "main" = f(x, zeta) (PrimeNet); "priming" = g(k(x)) alone, from the same
    # checkpoint (e.g. `lerobot-eval --policy.path=CKPT --policy.inference=priming`), to read how much
    # of PrimeNet's score its prime already has.
    inference: str = "main"

    # --- Training --------------------------------------------------------------------------------
    # "joint" trains g and f together end to end (the paper); "two_stage" first trains only g for
    # `two_stage_priming_steps` optimisation steps, then freezes g and trains only f ("w/o end-to-end").
    training_mode: str = "joint"
    # Length of the first stage of `training_mode="two_stage"`, in optimisation steps.
    two_stage_priming_steps: int = 1000
    # Weight w of the priming loss l(g(k(x)), y) in the total loss.
    priming_loss_weight: float = 1.0

    @property
    def fusion_stage(self) -> str:
        """The fusion actually built: ``fusion`` with "auto" resolved from the input features."""
        if self.fusion != "auto":
            return self.fusion
        has_camera = any(ft.type is FeatureType.VISUAL for ft in self.observation_features.values())
        return "late" if has_camera else "output"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("priming_input", self.priming_input, MODULE_INPUT_CHOICES)
        check_choice("main_input", self.main_input, MODULE_INPUT_CHOICES)
        check_choice("fusion", self.fusion, FUSION_CHOICES)
        check_choice("zeta_source", self.zeta_source, ZETA_CHOICES)
        check_choice("training_mode", self.training_mode, TRAINING_MODE_CHOICES)
        check_choice("zeta_activation", self.zeta_activation, ZETA_ACTIVATION_CHOICES)
        check_choice("inference", self.inference, INFERENCE_CHOICES)
        if self.residual and self.zeta_source != "output":
            raise ValueError(
                f"`residual=true` adds zeta to the action, so zeta must be an action: zeta_source='output', "
                f"got {self.zeta_source!r}."
            )
        if self.share_encoder:
            self._check_shared_encoder()
        if self.zeta_source == "early_feature" and len(self.hidden_dims) < 2:
            raise ValueError(
                "`zeta_source='early_feature'` needs at least two hidden layers in `hidden_dims`."
            )
        if self.priming_loss_weight < 0:
            raise ValueError(f"`priming_loss_weight` must be >= 0, got {self.priming_loss_weight}.")
        if self.two_stage_priming_steps < 0:
            raise ValueError(f"`two_stage_priming_steps` must be >= 0, got {self.two_stage_priming_steps}.")

    def _check_shared_encoder(self) -> None:
        """`share_encoder` puts g on f's encoder and trunk: g must see the key input, f the history, zeta
        be g's action, and zeta join after the trunk."""
        needed = {
            "priming_input": (self.priming_input, "key"),
            "main_input": (self.main_input, "history"),
            "zeta_source": (self.zeta_source, "output"),
            "training_mode": (self.training_mode, "joint"),
        }
        for name, (value, required) in needed.items():
            if value != required:
                raise ValueError(f"`share_encoder=true` needs {name}={required!r}, got {value!r}.")
        if self.fusion not in SHARED_ENCODER_FUSIONS:
            raise ValueError(
                f"`share_encoder=true` needs zeta to join after the shared trunk: fusion in "
                f"{list(SHARED_ENCODER_FUSIONS)}, got {self.fusion!r}."
            )
