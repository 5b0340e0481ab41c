"""Image-based urban driving (the paper's CARLA NoCrash setting) as a highway-env environment.

:class:`UrbanCorridorEnv` is a small ``highway_env.envs.common.abstract.AbstractEnv`` subclass: the
signalised corridor of :mod:`.urban_corridor`, driven with a continuous action ``[steer, accel]`` in
``[-1, 1]`` (negative accel = brake; the car never reverses), observed as ONE top-down grayscale frame
per step, ``{"pixels": {"top": uint8 (H, W, 1)}}`` -- LeRobot's ``preprocess_observation`` turns it
into ``observation.images.top`` (B, 1, H, W). The paper's 7-frame input is the policy's history
(``n_obs_steps=7``), stacked at load time by delta timestamps and at evaluation by the policy's queue,
so nothing is stacked inside the env (and no stack starts black at reset).

No speed anywhere in the observation: the frame is drawn from positions only (the ego's tyres are not
drawn at its steering angle; headings under 2 degrees are drawn straight, as highway-env does).

Per-episode metrics in ``info`` (as CARLA NoCrash): ``is_success`` (route end reached), ``collision``,
``off_road``, ``timeout`` (route time limit or standing still too long), ``progress`` (% of the route),
``red_light_violations``, ``stops``; ``info["true_observation"]`` is the privileged state the expert
reads (layout :data:`PRIVILEGED_FEATURES`), never shown to the policy.
"""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pygame
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.observation import ObservationType
from highway_env.road.graphics import RoadGraphics, WorldSurface

from .urban_corridor import (
    GREEN,
    LANE_WIDTH,
    LIGHT_NAMES,
    RED,
    CorridorRoad,
    EgoVehicle,
    SignalAwareIDMVehicle,
    TrafficLight,
    corridor_network,
)
from .urban_driving_spec import (
    IMAGE_CHANNEL_CHOICES,
    LIGHT_MODE_CHOICES,
    SIGNAL_CHOICES,
    TRAFFIC_CHOICES,
    TRAFFIC_LEVELS,
    VIEW_CHOICES,
)

# mean spacing [m] between spawned cars on each lane, per traffic level
TRAFFIC_SPACING = {"empty": None, "regular": 45.0, "dense": 22.0}

# actuators: action in [-1, 1] -> physical command
MAX_STEERING = 0.3  # [rad]
MAX_ACCELERATION = 3.0  # [m/s^2] at accel = +1
MAX_BRAKING = 6.0  # [m/s^2] at accel = -1

SENSOR_RANGE = 100.0
# per-route metrics (CARLA NoCrash's, plus red-light violations and full stops)
ROUTE_METRICS = (
    "is_success",
    "collision",
    "off_road",
    "timeout",
    "outcome",
    "progress",
    "red_light_violations",
    "stops",
    "traffic",
)

LIGHT_COLOURS = {0: (0, 255, 0), 1: (255, 190, 0), 2: (255, 0, 0)}  # luminance 150 / 188 / 76
# signal heads ("heads"): a dark housing on the verge beside the stop line, three lamps across the road
# direction (red outermost), an unlit lamp dark grey
HEAD_GAP_M = 0.3  # [m] from the road's edge to the housing
HEAD_ORDER = (2, 1, 0)  # red, amber, green from the outside in
HEAD_HOUSING, HEAD_UNLIT, STOP_LINE = (20, 20, 20), (30, 30, 30), (255, 255, 255)
EGO_COLOUR = (50, 200, 0)  # luminance 132; traffic is highway-env's blue (176), the road grey (100)
LUMINANCE = np.array([0.2989, 0.5870, 0.1140])
# the forward view: a camera at the ego, CAMERA_HEIGHT_M above the road and looking along it (90 degrees
# across), over a top-down drawing of FORWARD_RANGE_M ahead and FORWARD_SPAN_M across at FORWARD_SCALING
CAMERA_HEIGHT_M = 1.5
HORIZON_FRACTION = 0.3  # the horizon's row, as a fraction of the frame height from the top
FORWARD_RANGE_M, FORWARD_SPAN_M, FORWARD_SCALING = 80.0, 25.6, 4.0
SKY = 170.0  # grey level above the horizon and beyond the drawn range
HEAD_TOP_M = 3.5  # [m] a signal head's top above the road, in the forward view
CAMERA_STREAM = 7919  # mixed into a seeded reset's seed for the camera's noise and lighting stream


class _FrameObservation(ObservationType):
    """The env's observation: one top-down grayscale frame, LeRobot-style ``{"pixels": {"top": ...}}``.

    ``image_channels=3`` repeats the grayscale frame in three channels (the input torchvision backbones
    of stock LeRobot policies are built for; no colour is added). ``blank_state`` adds ``agent_pos``, a
    one-element state that is always 0: Diffusion and VQ-BeT cannot be built without
    ``observation.state``, and a constant one gives them the architecture without any information the
    other methods lack."""

    def space(self) -> gym.spaces.Space:
        h, w = self.env.frame_shape
        frame = gym.spaces.Box(0, 255, shape=(h, w, self.env.config["image_channels"]), dtype=np.uint8)
        spaces = {"pixels": gym.spaces.Dict({"top": frame})}
        if self.env.config["blank_state"]:
            spaces["agent_pos"] = gym.spaces.Box(0.0, 0.0, shape=(1,), dtype=np.float32)
        return gym.spaces.Dict(spaces)

    def observe(self) -> dict:
        frame = np.repeat(self.env.render_frame()[..., None], self.env.config["image_channels"], axis=-1)
        obs = {"pixels": {"top": frame}}
        if self.env.config["blank_state"]:
            obs["agent_pos"] = np.zeros(1, dtype=np.float32)
        return obs


def grey_levels(rgb: np.ndarray) -> np.ndarray:
    """Grey levels (float) of an (..., 3) array of RGB pixels."""
    return np.dot(rgb, LUMINANCE)


@functools.cache
def forward_view_map(height: int, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each pixel of a (height, width) forward view: the distance ahead and across [m] of the road
    point it sees (a pinhole camera CAMERA_HEIGHT_M above a flat road, 90 degrees across), and whether it
    sees the drawn road at all (below the horizon, within FORWARD_RANGE_M)."""
    focal = width / 2
    below = np.arange(height)[:, None] - HORIZON_FRACTION * height + 0.5
    on_ground = below > 0
    ahead = np.where(on_ground, focal * CAMERA_HEIGHT_M / np.where(on_ground, below, 1.0), np.inf)
    across = (np.arange(width)[None, :] - width / 2 + 0.5) * np.where(on_ground, ahead, 0.0) / focal
    seen = on_ground & (ahead < FORWARD_RANGE_M)
    shape = (height, width)
    return np.broadcast_to(np.where(seen, ahead, 0.0), shape), across, np.broadcast_to(seen, shape)


class UrbanCorridorEnv(AbstractEnv):
    """The signalised corridor (see the module docstring). Options go in highway-env's config dict."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update(
            {
                "traffic": "regular",  # empty / regular / dense, or "mixed": one drawn per episode
                "light_mode": "approach",  # or fixed_cycle
                "route_length": 500.0,  # [m]
                "lanes": 2,
                "speed_limit": 12.0,  # [m/s]
                "lights": 3,
                "light_turn_probability": 0.85,  # approach mode: share of lights that turn red
                "trigger_distance": (25.0, 40.0),  # [m] approach mode, sampled per light
                "amber_s": 2.0,
                "red_s": (4.0, 8.0),  # sampled per light
                "green_s": 10.0,  # fixed_cycle mode
                "policy_frequency": 5,  # [Hz] = the dataset fps
                "simulation_frequency": 15,  # [Hz]
                "time_limit_s": 120.0,  # route time limit
                "standstill_limit_s": 20.0,  # standing still longer than this is a timeout
                "frame_width": 128,  # [px] along the road
                "frame_height": 64,  # [px] across it
                "scaling": 2.5,  # [px/m]: 51 m of road in view, ~47 m ahead of the ego
                "ego_position": 0.07,  # the ego's place along the frame (0 = rear edge)
                "render_scale": 3,  # env.render() (videos) is this many times the frame size, in colour
                "image_channels": 1,  # 1 = grayscale; 3 = the same frame in 3 channels (torchvision backbones)
                "blank_state": False,  # add agent_pos = [0.0] (policies that require observation.state)
                "signals": "bars",  # or "heads": small signal heads on the verge and white stop lines
                "signal_lamp_m": 0.8,  # [m] a head's lamp size (2 px at the default 2.5 px/m)
                "view": "top",  # or "forward": a perspective camera at the ego looking down the road
                # camera-like frames: per-pixel Gaussian sensor noise [grey levels], drawn afresh each frame,
                # and per-route lighting, the frame's brightness scaled by a gain drawn from [1 - j, 1 + j]
                "pixel_noise_std": 0.0,
                "lighting_jitter": 0.0,
            }
        )
        return config

    def __init__(self, config: dict | None = None, render_mode: str | None = "rgb_array") -> None:
        self._surfaces: dict[tuple[int, int], WorldSurface] = {}
        # Final metrics of every route started by a *seeded* reset. LeRobot's eval seeds each batch's
        # resets and ignores the autoreset episodes that follow a finished one, so this log holds
        # exactly the routes it counted (read by lerobot_primenet.bench.evaluate).
        self.route_log: list[dict] = []
        self._logging = False
        # The camera's noise and lighting draw from a stream of their own, so turning them on leaves the
        # traffic and lights of a seeded route as they were.
        self._camera_rng = np.random.default_rng()
        self._lighting_gain = 1.0
        self._check_config({**self.default_config(), **(config or {})})
        super().__init__(config, render_mode)

    @staticmethod
    def _check_config(c: dict) -> None:
        if c["traffic"] not in TRAFFIC_CHOICES:
            raise ValueError(
                f"Unknown traffic level {c['traffic']!r}; choose one of {list(TRAFFIC_CHOICES)}."
            )
        if c["light_mode"] not in LIGHT_MODE_CHOICES:
            raise ValueError(
                f"Unknown light_mode {c['light_mode']!r}; choose one of {list(LIGHT_MODE_CHOICES)}."
            )
        if c["image_channels"] not in IMAGE_CHANNEL_CHOICES:
            raise ValueError(
                f"image_channels must be one of {list(IMAGE_CHANNEL_CHOICES)}, got {c['image_channels']!r}."
            )
        if c["signals"] not in SIGNAL_CHOICES:
            raise ValueError(f"Unknown signals {c['signals']!r}; choose one of {list(SIGNAL_CHOICES)}.")
        if c["simulation_frequency"] % c["policy_frequency"]:
            raise ValueError("simulation_frequency must be a multiple of policy_frequency.")
        if not c["pixel_noise_std"] >= 0:
            raise ValueError(f"pixel_noise_std must be >= 0 (grey levels), got {c['pixel_noise_std']!r}.")
        if c["view"] not in VIEW_CHOICES:
            raise ValueError(f"Unknown view {c['view']!r}; choose one of {list(VIEW_CHOICES)}.")
        if not c["signal_lamp_m"] > 0:
            raise ValueError(f"signal_lamp_m must be > 0 (metres), got {c['signal_lamp_m']!r}.")
        if not 0 <= c["lighting_jitter"] < 1:
            raise ValueError(f"lighting_jitter must be in [0, 1), got {c['lighting_jitter']!r}.")

    # --- spaces ------------------------------------------------------------------------------------
    @property
    def frame_shape(self) -> tuple[int, int]:
        return int(self.config["frame_height"]), int(self.config["frame_width"])

    def define_spaces(self) -> None:
        self.observation_type = _FrameObservation(self)
        self.observation_space = self.observation_type.space()
        self.action_type = None
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def update_metadata(self, video_real_time_ratio: int = 1) -> None:
        self.metadata = {**self.metadata, "render_fps": int(self.config["policy_frequency"])}

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.config["time_limit_s"] * self.config["policy_frequency"]))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._logging = seed is not None
        if seed is not None:
            self._camera_rng = np.random.default_rng([seed, CAMERA_STREAM])
        jitter = self.config["lighting_jitter"]
        self._lighting_gain = 1.0 + self._camera_rng.uniform(-jitter, jitter) if jitter else 1.0
        return super().reset(seed=seed, options=options)

    # --- scene ---------------------------------------------------------------------------------------
    def _reset(self) -> None:
        c, rng = self.config, self.np_random
        self.traffic_level = c["traffic"] if c["traffic"] != "mixed" else str(rng.choice(TRAFFIC_LEVELS))
        length = float(c["route_length"])
        network = corridor_network(c["lanes"], length + 60.0, c["speed_limit"])
        self.road = CorridorRoad(
            network=network,
            np_random=np.random.RandomState(int(rng.integers(2**31))),
            lights=self._make_lights(length, rng),
            route_length=length,
        )
        ego_lane = int(rng.integers(c["lanes"]))
        lane = network.get_lane(("0", "1", ego_lane))
        self.start_x = 10.0
        ego = EgoVehicle(self.road, lane.position(self.start_x, 0.0), heading=0.0, speed=0.0)
        ego.color = EGO_COLOUR
        self.road.vehicles.append(ego)
        self.road.ego = ego
        self.vehicle = ego
        self._spawn_traffic(ego, rng)
        self.sim_time = 0.0
        self.standstill_s = 0.0
        self.red_light_violations = 0
        self.stops = 0
        self._moving = False
        self.outcome: str | None = None

    def _make_lights(self, length: float, rng: np.random.Generator) -> list[TrafficLight]:
        c = self.config
        n = int(c["lights"])
        first, last = 120.0, length - 80.0
        xs = np.linspace(first, last, n) if n > 1 else np.array([(first + last) / 2])[:n]
        lights = []
        for x in xs:
            red = float(rng.uniform(*c["red_s"]))
            lights.append(
                TrafficLight(
                    x=float(x + rng.uniform(-15, 15)),
                    mode=c["light_mode"],
                    turns=bool(rng.random() < c["light_turn_probability"]),
                    trigger_distance=float(rng.uniform(*c["trigger_distance"])),
                    amber_s=float(c["amber_s"]),
                    red_s=red,
                    green_s=float(c["green_s"]),
                    phase_s=float(rng.uniform(0, c["green_s"] + c["amber_s"] + red)),
                )
            )
        return lights

    def _spawn_traffic(self, ego: EgoVehicle, rng: np.random.Generator) -> None:
        spacing = TRAFFIC_SPACING[self.traffic_level]
        if spacing is None:
            return
        limit = float(self.config["speed_limit"])
        for lane_id in range(self.config["lanes"]):
            lane = self.road.network.get_lane(("0", "1", lane_id))
            x = ego.position[0] - 50.0 + rng.uniform(0, spacing)
            while x < self.config["route_length"]:
                clear = lane_id != ego.lane_index[2] or not (
                    ego.position[0] - 30.0 < x < ego.position[0] + 15.0
                )
                if clear:
                    speed = limit * rng.uniform(0.6, 0.95)
                    car = SignalAwareIDMVehicle(
                        self.road,
                        lane.position(x, 0.0),
                        heading=0.0,
                        speed=speed,
                        target_speed=limit * rng.uniform(0.8, 1.0),
                    )
                    self.road.vehicles.append(car)
                x += spacing * rng.uniform(0.7, 1.3)

    # --- dynamics -------------------------------------------------------------------------------------
    def step(self, action):
        if self.road is None or self.outcome is not None:
            raise RuntimeError("Call reset() before step() (the episode has ended).")
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        steer = float(action[0]) * MAX_STEERING
        accel = float(action[1]) * (MAX_ACCELERATION if action[1] >= 0 else MAX_BRAKING)
        x_before = self.vehicle.position[0]
        self._simulate({"steering": steer, "acceleration": accel})
        self.time += 1.0 / self.config["policy_frequency"]
        obs = self.observation_type.observe()
        terminated, truncated = self._outcome()
        reward = (self.vehicle.position[0] - x_before) / (self.config["route_length"] - self.start_x)
        if self.outcome in ("collision", "off_road"):
            reward -= 1.0
        info = self._info(obs, action)
        if self.outcome is not None and self._logging:
            self.route_log.append({k: info[k] for k in ROUTE_METRICS})
            self._logging = False
        return obs, float(reward), terminated, truncated, info

    def _simulate(self, action: dict | None = None) -> None:
        frames = int(self.config["simulation_frequency"] // self.config["policy_frequency"])
        dt = 1.0 / self.config["simulation_frequency"]
        ego = self.vehicle
        for _ in range(frames):
            ego.act(dict(action))
            self.road.act()
            front_before = ego.position[0] + ego.LENGTH / 2
            self.road.step(dt)
            self.steps += 1
            self.sim_time += dt
            front = ego.position[0] + ego.LENGTH / 2
            for light in self.road.lights:
                if front_before < light.x <= front and light.state == RED:
                    self.red_light_violations += 1
                light.update(self.sim_time, front)
            if ego.speed < 0.1:
                self.standstill_s += dt
                if self._moving:
                    self.stops += 1
                self._moving = False
            else:
                self.standstill_s = 0.0
                self._moving = self._moving or ego.speed > 1.0

    def _outcome(self) -> tuple[bool, bool]:
        ego = self.vehicle
        if ego.position[0] >= self.config["route_length"]:
            self.outcome = "success"
        elif ego.crashed:
            self.outcome = "collision"
        elif not ego.lane.on_lane(ego.position):
            self.outcome = "off_road"
        elif self.standstill_s > self.config["standstill_limit_s"] + 1e-6:
            self.outcome = "timeout_standstill"
        elif self.time >= self.config["time_limit_s"] - 1e-9:
            self.outcome = "timeout_route"
        return self._is_terminated(), self._is_truncated()

    def _is_terminated(self) -> bool:
        return self.outcome in ("success", "collision", "off_road")

    def _is_truncated(self) -> bool:
        return self.outcome is not None and self.outcome.startswith("timeout")

    # --- info ----------------------------------------------------------------------------------------
    def privileged_state(self) -> np.ndarray:
        """What the privileged expert reads (layout :data:`PRIVILEGED_FEATURES`); never observed."""
        ego, road = self.vehicle, self.road
        lane = ego.lane
        lateral = float(lane.local_coordinates(ego.position)[1])
        leader, _ = road.neighbour_vehicles(ego, ego.lane_index)
        gap, leader_speed = SENSOR_RANGE, ego.speed
        if leader is not None:
            gap = min(SENSOR_RANGE, leader.position[0] - ego.position[0] - (leader.LENGTH + ego.LENGTH) / 2)
            leader_speed = leader.speed
        front = ego.position[0] + ego.LENGTH / 2
        light = road.next_light(front)
        stop_distance = SENSOR_RANGE if light is None else min(SENSOR_RANGE, light.x - front)
        state = GREEN if light is None else light.state
        progress = self.progress()
        return np.array(
            [ego.speed, lateral, ego.heading, gap, leader_speed, stop_distance, state, progress],
            dtype=np.float32,
        )

    def progress(self) -> float:
        """Share of the route driven, from the start position to the route end, in [0, 1]."""
        done = (self.vehicle.position[0] - self.start_x) / (self.config["route_length"] - self.start_x)
        return float(min(1.0, max(0.0, done)))

    def _info(self, obs, action=None) -> dict:
        progress = 100.0 * self.progress()
        return {
            "true_observation": self.privileged_state(),
            "is_success": self.outcome == "success",
            "collision": self.outcome == "collision",
            "off_road": self.outcome == "off_road",
            "timeout": bool(self.outcome and self.outcome.startswith("timeout")),
            "outcome": self.outcome or "running",
            "progress": progress,
            "red_light_violations": self.red_light_violations,
            "stops": self.stops,
            "traffic": self.traffic_level,
            "lights": [LIGHT_NAMES[light.state] for light in self.road.lights],
        }

    # --- rendering -------------------------------------------------------------------------------------
    def _draw(
        self, size: tuple[int, int], scaling: float, ego_position: float | None = None, heads: bool = True
    ) -> WorldSurface:
        """Draw the scene around the ego onto a (cached) highway-env world surface of ``size`` (W, H), the
        ego at ``ego_position`` of the width (default: the config's). ``heads=False`` leaves the signal
        heads out (the forward view's ground: its heads stand upright, drawn by the camera)."""
        surface = self._surfaces.get(size)
        if surface is None:
            surface = self._surfaces[size] = WorldSurface(size, 0, pygame.Surface(size))
        surface.scaling = scaling
        width_m, height_m = size[0] / scaling, size[1] / scaling
        behind = self.config["ego_position"] if ego_position is None else ego_position
        surface.origin = np.array(
            [self.vehicle.position[0] - behind * width_m, self._road_centre - height_m / 2]
        )
        RoadGraphics.display(self.road, surface)
        top, bottom = -LANE_WIDTH / 2, LANE_WIDTH * (self.config["lanes"] - 0.5)
        for light in self.road.lights:
            x0, y0 = surface.pos2pix(light.x, top)
            _, y1 = surface.pos2pix(light.x, bottom)
            if self.config["signals"] == "bars":
                colour, width = LIGHT_COLOURS[light.state], max(2, surface.pix(1.5))
            else:
                colour, width = STOP_LINE, max(1, surface.pix(0.5))
                if heads:
                    self._draw_signal_head(surface, light, top, self.config["signal_lamp_m"])
            pygame.draw.rect(surface, colour, (x0, y0, width, y1 - y0))
        RoadGraphics.display_traffic(self.road, surface, offscreen=True)
        return surface

    @staticmethod
    def _draw_signal_head(surface: WorldSurface, light, road_edge: float, lamp_m: float) -> None:
        """A signal head on the verge outside ``road_edge`` (the road's outer edge, y), beside the stop line:
        three square lamps of ``lamp_m`` metres (at least a pixel)."""
        lamp = max(1, surface.pix(lamp_m))
        x0, y_edge = surface.pos2pix(light.x, road_edge - HEAD_GAP_M)
        y0 = y_edge - 3 * lamp
        pygame.draw.rect(surface, HEAD_HOUSING, (x0, y0, lamp, 3 * lamp))
        for slot, state in enumerate(HEAD_ORDER):
            colour = LIGHT_COLOURS[state] if light.state == state else HEAD_UNLIT
            pygame.draw.rect(surface, colour, (x0, y0 + slot * lamp, lamp, lamp))

    @property
    def _road_centre(self) -> float:
        return LANE_WIDTH * (self.config["lanes"] - 1) / 2

    def _grey(self, surface: WorldSurface) -> np.ndarray:
        return grey_levels(pygame.surfarray.array3d(surface).transpose(1, 0, 2))

    def _forward_view(self) -> np.ndarray:
        """The scene from a camera at the ego looking down the road (grey levels, float (H, W)): each
        pixel below the horizon looks up the road point it sees in a top-down drawing of the road ahead."""
        h, w = self.frame_shape
        size = (int(FORWARD_RANGE_M * FORWARD_SCALING), int(FORWARD_SPAN_M * FORWARD_SCALING))
        ground = pygame.surfarray.array3d(self._draw(size, FORWARD_SCALING, ego_position=0.0, heads=False))
        ahead, across, seen = forward_view_map(h, w)
        centre = (self.vehicle.position[1] - self._road_centre) * FORWARD_SCALING + size[1] / 2
        rows = np.clip((across * FORWARD_SCALING + centre).astype(int), 0, size[1] - 1)
        cols = np.clip((ahead * FORWARD_SCALING).astype(int), 0, size[0] - 1)
        view = np.where(seen, grey_levels(ground[cols, rows]), SKY)  # only the pixels the camera sees
        if self.config["signals"] == "heads":
            for light in self.road.lights:
                self._draw_upright_head(view, light)
        return view

    def _draw_upright_head(self, view: np.ndarray, light) -> None:
        """A signal head standing HEAD_TOP_M high on the verge, drawn into the forward view as a pinhole
        camera sees an upright object: three lamps stacked, red on top, ``signal_lamp_m`` each."""
        h, w = view.shape
        ahead = light.x - self.vehicle.position[0]
        if not 1.0 < ahead < FORWARD_RANGE_M:
            return
        lamp_m, focal = self.config["signal_lamp_m"], w / 2
        across = -LANE_WIDTH / 2 - HEAD_GAP_M - lamp_m / 2 - self.vehicle.position[1]
        size = max(1, round(focal * lamp_m / ahead))
        u = round(w / 2 - 0.5 + focal * across / ahead - size / 2)
        for slot, state in enumerate(HEAD_ORDER):
            height = HEAD_TOP_M - (slot + 0.5) * lamp_m
            v = round(HORIZON_FRACTION * h - 0.5 + focal * (CAMERA_HEIGHT_M - height) / ahead - size / 2)
            colour = LIGHT_COLOURS[state] if light.state == state else HEAD_UNLIT
            top, left = max(v, 0), max(u, 0)
            view[top : max(v + size, 0), left : max(u + size, 0)] = float(np.dot(colour, LUMINANCE))

    def render_frame(self) -> np.ndarray:
        """The policy's frame: uint8 grayscale (H, W), with the camera's lighting and noise if set."""
        h, w = self.frame_shape
        if self.config["view"] == "forward":
            grey = self._forward_view()
        else:
            grey = self._grey(self._draw((w, h), self.config["scaling"]))
        if self._lighting_gain != 1.0:
            grey = grey * self._lighting_gain
        if self.config["pixel_noise_std"]:
            grey = grey + self._camera_rng.normal(0.0, self.config["pixel_noise_std"], grey.shape)
        return grey.clip(0, 255).astype(np.uint8)

    def render(self) -> np.ndarray:
        """A larger colour view of the same scene, for videos (``lerobot-eval``)."""
        h, w = self.frame_shape
        k = int(self.config["render_scale"])
        surface = self._draw((w * k, h * k), self.config["scaling"] * k)
        return np.ascontiguousarray(pygame.surfarray.array3d(surface).transpose(1, 0, 2))

    def close(self) -> None:
        self._surfaces.clear()
        super().close()

    # LeRobot's eval asks the (vector) env for these; a missing one kills an AsyncVectorEnv worker.
    @property
    def task_description(self) -> str:
        return f"urban corridor ({self.config['traffic']} traffic, {self.config['light_mode']} lights)"

    @property
    def task(self) -> str:
        return self.task_description

    @property
    def _max_episode_steps(self) -> int:
        return self.max_episode_steps


def make_urban_driving_env(
    traffic: str = "regular",
    light_mode: str = "approach",
    render_mode: str | None = "rgb_array",
    **config,
) -> UrbanCorridorEnv:
    """Build the corridor; any other highway-env style option (see ``default_config``) as a keyword."""
    unknown = set(config) - set(UrbanCorridorEnv.default_config())
    if unknown:
        raise ValueError(f"Unknown urban driving option(s) {sorted(unknown)}.")
    return UrbanCorridorEnv({"traffic": traffic, "light_mode": light_mode, **config}, render_mode=render_mode)
