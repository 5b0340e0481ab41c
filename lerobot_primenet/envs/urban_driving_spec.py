"""Names and choices of the ``urban_driving`` env type, shared by its config
(:mod:`.configuration_urban_driving`) and its implementation (:mod:`.urban_driving`) so that neither
imports the other."""

from lerobot.utils.constants import OBS_IMAGES

GYM_ID = "lerobot_primenet/UrbanDriving-v0"
TRAFFIC_LEVELS = ("empty", "regular", "dense")  # CARLA NoCrash's
TRAFFIC_CHOICES = (*TRAFFIC_LEVELS, "mixed")
# DART noise of the driving demonstrations: bursts on 10% of the steps (recorder and expert benchmark)
DRIVING_DART_NOISE = {"std": 0.4, "fraction": 0.1}
LIGHT_MODE_CHOICES = ("approach", "fixed_cycle")
# how a traffic light is drawn: "bars" = a full-width bar across the lanes in the light's shade (the stop
# line itself); "heads" = a small signal head on the verge (three lamps, the lit one in its colour) and a
# white stop line that looks the same in every state, as a dashboard camera sees a signal
SIGNAL_CHOICES = ("bars", "heads")
VIEW_CHOICES = ("top", "forward")
IMAGE_CHANNEL_CHOICES = (1, 3)  # grayscale, or grayscale repeated for torchvision (ImageNet-style) backbones
IMAGE_KEY = f"{OBS_IMAGES}.top"
# Layout of the privileged state in info["true_observation"] (what the expert reads; never observed).
PRIVILEGED_FEATURES = (
    "speed",  # [m/s]
    "lateral_offset",  # [m] from the nearest lane centre (+y)
    "heading",  # [rad]
    "leader_gap",  # [m] bumper to bumper to the car ahead in the ego lane (capped at SENSOR_RANGE)
    "leader_speed",  # [m/s] (the ego's speed when there is none)
    "stop_line_distance",  # [m] front bumper to the next stop line (capped at SENSOR_RANGE)
    "light_state",  # 0 green, 1 amber, 2 red (of that next light; 0 when none)
    "progress",  # share of the route driven, in [0, 1]
)
