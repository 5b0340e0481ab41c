"""LeRobot env type ``urban_driving``: ``--env.type=urban_driving --env.traffic=dense``.

The signalised corridor of :mod:`.urban_driving` (highway-env), observed as one grayscale top-down
frame per step (``observation.images.top``, 1 x H x W); the policy's ``n_obs_steps`` makes the
paper's frame stack. highway-env is imported only when an env is built, so the plugin (and this
config) loads without it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from .urban_driving_spec import (  # noqa: F401  (re-exported: the env type's public names)
    DRIVING_DART_NOISE,
    GYM_ID,
    IMAGE_CHANNEL_CHOICES,
    IMAGE_KEY,
    LIGHT_MODE_CHOICES,
    PRIVILEGED_FEATURES,
    SIGNAL_CHOICES,
    TRAFFIC_CHOICES,
    TRAFFIC_LEVELS,
    VIEW_CHOICES,
)
from .vector_envs import FrozenFinishedEpisodes


@EnvConfig.register_subclass("urban_driving")
@dataclass
class UrbanDrivingEnv(FrozenFinishedEpisodes, EnvConfig):
    """Image-based urban driving, the CARLA NoCrash stand-in (see :mod:`lerobot_primenet.envs.urban_driving`).

    Attributes:
        traffic: ``empty`` / ``regular`` / ``dense`` (NoCrash's traffic levels), or ``mixed`` (one level
            drawn per episode; the default for recording demonstrations).
        light_mode: ``approach`` (lights turn amber/red as the ego approaches: real stops and restarts in
            every route) or ``fixed_cycle``.
        fps: control rate; must divide the 15 Hz simulation.
        episode_length: route time limit in steps (``time_limit_s`` x fps).
        frame_height / frame_width: the observed frame [px]; ``scaling`` [px/m] sets how far ahead it sees.
        render_scale: videos are this many times the frame size, in colour.
        image_channels: 1 (grayscale, what the plugin's policies read) or 3 (the same grayscale frame in
            three channels, for stock LeRobot policies whose torchvision backbones expect RGB).
        blank_state: add ``observation.state`` = [0.0] (always): Diffusion and VQ-BeT cannot be built
            without a state; a constant one carries no information the image does not.
        signals: ``bars`` (each light a full-width bar across the lanes in its shade) or ``heads`` (a
            signal head of a few pixels on the verge, lit lamp in its colour, and a white stop line).
            With ``heads``, ``frame_height=40`` keeps the road and the heads and drops most of the verge.
        view: ``top`` (the road from above, the ego near the rear edge) or ``forward`` (a perspective camera
            at the ego, 1.5 m above the road, looking 80 m down it; videos stay top-down).
        signal_lamp_m: with ``heads``, the size of a lamp [m]; 0.8 is 2 px at the default scaling, 0.4 one.
        pixel_noise_std: camera sensor noise, the std [grey levels, 0-255] of Gaussian noise added to every
            pixel of every frame (0 = none).
        lighting_jitter: per-route lighting, the frame's brightness scaled by a gain drawn uniformly from
            [1 - lighting_jitter, 1 + lighting_jitter] at each route's start (0 = none).
    """

    task: str | None = "UrbanCorridor"
    traffic: str = "regular"
    light_mode: str = "approach"
    fps: int = 5
    episode_length: int = 600
    frame_height: int = 64
    frame_width: int = 128
    scaling: float = 2.5
    render_scale: int = 3
    image_channels: int = 1
    blank_state: bool = False
    signals: str = "bars"
    signal_lamp_m: float = 0.8
    view: str = "top"
    pixel_noise_std: float = 0.0
    lighting_jitter: float = 0.0
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=lambda: {ACTION: ACTION, "pixels/top": IMAGE_KEY})

    def __post_init__(self) -> None:
        if self.traffic not in TRAFFIC_CHOICES:
            raise ValueError(
                f"Unknown `env.traffic` {self.traffic!r}; choose one of {list(TRAFFIC_CHOICES)}."
            )
        if self.light_mode not in LIGHT_MODE_CHOICES:
            raise ValueError(
                f"Unknown `env.light_mode` {self.light_mode!r}; choose one of {list(LIGHT_MODE_CHOICES)}."
            )
        if self.fps <= 0 or 15 % self.fps:
            raise ValueError(f"`env.fps` must divide the 15 Hz simulation (1, 3, 5 or 15), got {self.fps}.")
        if self.episode_length <= 0:
            raise ValueError(f"`env.episode_length` must be positive, got {self.episode_length}.")
        if self.image_channels not in IMAGE_CHANNEL_CHOICES:
            raise ValueError(
                f"`env.image_channels` must be one of {list(IMAGE_CHANNEL_CHOICES)}, got {self.image_channels}."
            )
        if self.signals not in SIGNAL_CHOICES:
            raise ValueError(f"Unknown `env.signals` {self.signals!r}; choose one of {list(SIGNAL_CHOICES)}.")
        if self.view not in VIEW_CHOICES:
            raise ValueError(f"Unknown `env.view` {self.view!r}; choose one of {list(VIEW_CHOICES)}.")
        if not self.signal_lamp_m > 0:
            raise ValueError(f"`env.signal_lamp_m` must be > 0 (metres), got {self.signal_lamp_m}.")
        if not self.pixel_noise_std >= 0:
            raise ValueError(f"`env.pixel_noise_std` must be >= 0 (grey levels), got {self.pixel_noise_std}.")
        if not 0 <= self.lighting_jitter < 1:
            raise ValueError(f"`env.lighting_jitter` must be in [0, 1), got {self.lighting_jitter}.")
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,)),
            "pixels/top": PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.frame_height, self.frame_width, self.image_channels)
            ),
        }
        if self.blank_state:
            self.features["agent_pos"] = PolicyFeature(type=FeatureType.STATE, shape=(1,))
            self.features_map.setdefault("agent_pos", OBS_STATE)

    @property
    def gym_id(self) -> str:
        return GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        """The highway-env config of the corridor (see ``UrbanCorridorEnv.default_config``)."""
        return {
            "traffic": self.traffic,
            "light_mode": self.light_mode,
            "policy_frequency": self.fps,
            "time_limit_s": self.episode_length / self.fps,
            "frame_height": self.frame_height,
            "frame_width": self.frame_width,
            "scaling": self.scaling,
            "render_scale": self.render_scale,
            "image_channels": self.image_channels,
            "blank_state": self.blank_state,
            "signals": self.signals,
            "signal_lamp_m": self.signal_lamp_m,
            "view": self.view,
            "pixel_noise_std": self.pixel_noise_std,
            "lighting_jitter": self.lighting_jitter,
        }

    @property
    def max_episode_steps(self) -> int:
        return self.episode_length
