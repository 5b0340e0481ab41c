"""A signalised urban corridor on highway-env: the stand-in for the paper's CARLA NoCrash driving.

The scenario is built so that the copycat shortcut of behavioural cloning hurts, as in CARLA: the ego
starts at rest on a ~500 m two-lane road with ~3 traffic lights that turn amber/red as it approaches, so
every route has real full stops and restarts, and the observation (top-down grayscale frames, see
:mod:`.urban_driving`) carries NO speed: speed can only be read from how the scene moves between frames.

Pieces, each a small subclass of highway-env's own classes (no fork):

* :class:`TrafficLight` -- a stop line with a light; ``approach`` mode (turns amber when the ego gets
  within a sampled trigger distance, then red for a sampled time, then green for good) or
  ``fixed_cycle`` (green / amber / red with a random phase).
* :class:`EgoVehicle` -- a plain kinematic ``Vehicle`` that cannot reverse (speed clamped to >= 0;
  stock highway-env lets a negative acceleration drive backwards) and whose front tyres are NOT drawn
  at the current steering angle (highway-env draws them for the exact classes ``Vehicle`` and
  ``BicycleVehicle`` only, which would leak the previous action into the image).
* :class:`SignalAwareIDMVehicle` -- IDM/MOBIL traffic that also stops for amber/red lights.
* :class:`CorridorRoad` -- a ``Road`` whose neighbour search and collision checks are vectorised/local
  (stock: O(N^2) pure Python), and whose vehicles far ahead of the ego are advanced at constant speed
  instead of being simulated (they are out of view and cannot interact with the ego), so dense traffic
  stays fast.
* :func:`corridor_network` -- highway-env's straight road network, of lanes along +x
  (:class:`CorridorLane`) whose coordinates and closest-lane search (:class:`CorridorNetwork`) take
  fewer numpy calls for the same numbers.

Tensor/array conventions: positions are metres, x along the road (the route runs from x=0 to
``route_length``), y across it (lane ``i`` has its centre at ``y = LANE_WIDTH * i``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

# pygame (imported by highway-env) prints a banner and swallows SIGTERM unless told otherwise.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_NO_SIGNAL_HANDLERS", "1")

import numpy as np  # noqa: E402
from highway_env.road.lane import LineType, StraightLane  # noqa: E402
from highway_env.road.road import LaneIndex, Road, RoadNetwork  # noqa: E402
from highway_env.vehicle.behavior import IDMVehicle  # noqa: E402
from highway_env.vehicle.kinematics import Vehicle  # noqa: E402

LANE_WIDTH = 4.0
GREEN, AMBER, RED = 0, 1, 2
LIGHT_NAMES = ("green", "amber", "red")


def idm_acceleration(
    speed: float,
    target_speed: float,
    gap: float | None,
    leader_speed: float,
    *,
    max_acc: float,
    comfort_dec: float,
    min_gap: float,
    time_headway: float,
    delta: float = 4.0,
) -> float:
    """The Intelligent Driver Model (Treiber et al. 2000) with a bumper-to-bumper ``gap`` (None: free road).

    Shared by the traffic's stop-line logic and the privileged expert, so both read lights the same way.
    """
    free = max_acc * (1.0 - (max(speed, 0.0) / max(target_speed, 1e-3)) ** delta)
    if gap is None:
        return free
    desired = (
        min_gap + speed * time_headway + speed * (speed - leader_speed) / (2 * np.sqrt(max_acc * comfort_dec))
    )
    return free - max_acc * (max(desired, 0.0) / max(gap, 1e-2)) ** 2


def should_stop(light_state: int, distance: float, speed: float, max_dec: float) -> bool:
    """Whether a driver ``distance`` metres before a stop line must stop: always at red, at amber only
    if it can still stop with deceleration ``max_dec`` (otherwise it clears the junction)."""
    if distance < 0 or light_state == GREEN:
        return False
    if light_state == RED:
        return True
    return speed * speed / (2 * max_dec) <= distance


@dataclass
class TrafficLight:
    """A stop line at ``x`` across all lanes with a light.

    ``approach`` mode: green until the ego's front bumper is within ``trigger_distance`` of the line
    (only if ``turns`` -- some lights stay green), then amber for ``amber_s``, red for ``red_s``, then
    green for the rest of the episode. ``fixed_cycle``: green ``green_s`` / amber / red, shifted by
    ``phase_s``.
    """

    x: float
    mode: str = "approach"
    turns: bool = True
    trigger_distance: float = 35.0
    amber_s: float = 2.0
    red_s: float = 6.0
    green_s: float = 10.0
    phase_s: float = 0.0
    state: int = GREEN
    _switched_at: float | None = None

    def update(self, time: float, ego_front_x: float) -> None:
        if self.mode == "fixed_cycle":
            cycle = self.green_s + self.amber_s + self.red_s
            t = (time + self.phase_s) % cycle
            self.state = GREEN if t < self.green_s else AMBER if t < self.green_s + self.amber_s else RED
            return
        if self._switched_at is None:
            if self.turns and 0 <= self.x - ego_front_x <= self.trigger_distance:
                self._switched_at = time
            else:
                return
        elapsed = time - self._switched_at
        self.state = (
            AMBER if elapsed < self.amber_s else RED if elapsed < self.amber_s + self.red_s else GREEN
        )


class EgoVehicle(Vehicle):
    """The controlled car: kinematic bicycle, never reverses, tyres not drawn (see module docstring)."""

    MIN_SPEED = 0.0
    MAX_SPEED = 20.0

    def step(self, dt: float) -> None:
        super().step(dt)
        if self.speed < 0:
            self.speed = 0.0


class SignalAwareIDMVehicle(IDMVehicle):
    """highway-env's IDM/MOBIL car that also treats a stop line at amber/red as a standing obstacle."""

    STOP_DEC = 3.5  # [m/s^2] the braking it accepts to stop at amber

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        acc = super().acceleration(ego_vehicle, front_vehicle, rear_vehicle)
        road = self.road
        if ego_vehicle is not self or not isinstance(road, CorridorRoad):
            return acc
        front_x = self.position[0] + self.LENGTH / 2
        light = road.next_light(front_x)
        if light is None or not should_stop(light.state, light.x - front_x, self.speed, self.STOP_DEC):
            return acc
        stop = idm_acceleration(
            self.speed,
            self.target_speed,
            light.x - front_x,
            0.0,
            max_acc=self.COMFORT_ACC_MAX,
            comfort_dec=-self.COMFORT_ACC_MIN,
            min_gap=self.DISTANCE_WANTED - self.LENGTH,
            time_headway=self.TIME_WANTED,
            delta=self.DELTA,
        )
        return min(acc, stop)


class CorridorLane(StraightLane):
    """highway-env's ``StraightLane`` for a lane along +x. Its direction is exactly (1, 0), so the two dot
    products of ``StraightLane.local_coordinates`` are the offsets from its start: the same numbers, from
    two subtractions (the simulation asks every vehicle's coordinates several times a step)."""

    def __init__(self, start, end, **kwargs) -> None:
        super().__init__(start, end, **kwargs)
        if self.direction[0] != 1.0 or self.direction[1] != 0.0:
            raise ValueError(f"A CorridorLane runs along +x; got one from {start} to {end}.")

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        return float(position[0] - self.start[0]), float(position[1] - self.start[1])


class CorridorNetwork(RoadNetwork):
    """A ``RoadNetwork`` whose closest-lane search keeps the running minimum instead of a list for
    ``np.argmin``: the same lane (the first of equal distances), asked once per vehicle and step."""

    def get_closest_lane_index(self, position: np.ndarray, heading: float | None = None) -> LaneIndex:
        closest, closest_distance = None, None
        for _from, to_dict in self.graph.items():
            for _to, lanes in to_dict.items():
                for _id, lane in enumerate(lanes):
                    distance = lane.distance_with_heading(position, heading)
                    if closest_distance is None or distance < closest_distance:
                        closest, closest_distance = (_from, _to, _id), distance
        return closest


def corridor_network(lanes: int, length: float, speed_limit: float) -> CorridorNetwork:
    """highway-env's ``RoadNetwork.straight_road_network(lanes, length=length, speed_limit=speed_limit)``
    (lanes ``"0" -> "1"`` from x = 0, LANE_WIDTH apart, a solid line on both outer edges, stripes between)
    built of :class:`CorridorLane` in a :class:`CorridorNetwork`."""
    network = CorridorNetwork()
    for i in range(lanes):
        y = i * LANE_WIDTH
        line_types = [
            LineType.CONTINUOUS_LINE if i == 0 else LineType.STRIPED,
            LineType.CONTINUOUS_LINE if i == lanes - 1 else LineType.NONE,
        ]
        lane = CorridorLane([0.0, y], [length, y], line_types=line_types, speed_limit=speed_limit)
        network.add_lane("0", "1", lane)
    return network


# a gap this wide [m] is far above the rounding of highway-env's own separating-axis arithmetic
APART_MARGIN = 1e-6


def moving_box(vehicle: Vehicle, dt: float) -> tuple[float, ...]:
    """(x, y, cos, sin, half length, half width, dx, dy) of a vehicle's rectangle and its displacement
    over ``dt`` at its current velocity, as plain floats."""
    c, s = math.cos(vehicle.heading), math.sin(vehicle.heading)
    x, y = float(vehicle.position[0]), float(vehicle.position[1])
    speed = float(vehicle.speed)
    return x, y, c, s, vehicle.LENGTH / 2, vehicle.WIDTH / 2, speed * c * dt, speed * s * dt


def clearly_apart(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Whether two moving rectangles (:func:`moving_box`) are separated, with ``a`` swept over its
    displacement relative to ``b``, by more than ``APART_MARGIN`` along one of their four edge normals.

    highway-env's ``are_polygons_intersecting`` tests these same normals (computed from the polygons'
    corners), so on such a pair it finds neither an intersection nor a coming one, and its
    ``handle_collisions`` changes nothing: skipping the pair is exact, only cheaper.
    """
    ax, ay, ac, as_, al, aw, adx, ady = a
    bx, by, bc, bs, bl, bw, bdx, bdy = b
    rel_x, rel_y = adx - bdx, ady - bdy
    for ux, uy in ((ac, as_), (-as_, ac), (bc, bs), (-bs, bc)):
        centre_a, centre_b = ax * ux + ay * uy, bx * ux + by * uy
        radius_a = al * abs(ac * ux + as_ * uy) + aw * abs(-as_ * ux + ac * uy)
        radius_b = bl * abs(bc * ux + bs * uy) + bw * abs(-bs * ux + bc * uy)
        shift = rel_x * ux + rel_y * uy
        low_a, high_a = centre_a - radius_a + min(shift, 0.0), centre_a + radius_a + max(shift, 0.0)
        if max(centre_b - radius_b - high_a, low_a - centre_b - radius_b) > APART_MARGIN:
            return True
    return False


class CorridorRoad(Road):
    """A straight multi-lane ``Road`` with traffic lights and fast neighbour/collision handling.

    Vehicles inside ``[ego - behind, ego + ahead]`` are simulated by highway-env as usual; vehicles
    further ahead are advanced at constant speed (out of view, they cannot affect the ego); vehicles
    further behind, or past the end of the road, are removed.
    """

    def __init__(
        self, *args, lights: list[TrafficLight], route_length: float, window=(60.0, 150.0), **kwargs
    ):
        super().__init__(*args, **kwargs)
        self.lights = sorted(lights, key=lambda light: light.x)
        self.route_length = route_length
        self.behind, self.ahead = window
        self.ego: Vehicle | None = None
        self._cache: tuple[np.ndarray, np.ndarray, list] | None = None

    # --- lights ------------------------------------------------------------------------------------
    def next_light(self, front_x: float) -> TrafficLight | None:
        """The first stop line at or ahead of ``front_x`` (None past the last one)."""
        for light in self.lights:
            if light.x >= front_x:
                return light
        return None

    # --- traffic -----------------------------------------------------------------------------------
    def _active(self, vehicle: Vehicle) -> bool:
        if self.ego is None or vehicle is self.ego:
            return True
        return vehicle.position[0] - self.ego.position[0] <= self.ahead

    def act(self) -> None:
        self._cache = None
        for vehicle in self.vehicles:
            if self._active(vehicle):
                vehicle.act()

    def step(self, dt: float) -> None:
        for vehicle in self.vehicles:
            if self._active(vehicle):
                vehicle.step(dt)
            else:  # far ahead, out of view: constant speed along its lane
                vehicle.position[0] += vehicle.speed * dt
        self._cache = None
        self._collide(dt)
        if self.ego is not None:
            x0 = self.ego.position[0]
            self.vehicles = [
                v
                for v in self.vehicles
                if v is self.ego or (x0 - self.behind <= v.position[0] <= self.route_length + 20.0)
            ]

    def _collide(self, dt: float) -> None:
        """highway-env's pairwise collision handling, restricted to pairs that are close along x and
        not clearly apart (:func:`clearly_apart`: such a pair gets no collision and no impact from
        highway-env either)."""
        order = sorted(self.vehicles, key=lambda v: v.position[0])
        boxes = {id(v): moving_box(v, dt) for v in order}
        reach = 2 * Vehicle.LENGTH
        for i, vehicle in enumerate(order):
            for other in order[i + 1 :]:
                if other.position[0] - vehicle.position[0] > reach:
                    break
                if not clearly_apart(boxes[id(vehicle)], boxes[id(other)]):
                    vehicle.handle_collisions(other, dt)

    def _arrays(self):
        if self._cache is None:
            vehicles = list(self.vehicles)
            xs = np.array([v.position[0] for v in vehicles], dtype=np.float64)
            ys = np.array([v.position[1] for v in vehicles], dtype=np.float64)
            self._cache = (xs, ys, vehicles)
        return self._cache

    def neighbour_vehicles(self, vehicle, lane_index=None):
        """Same answer as ``Road.neighbour_vehicles`` on straight lanes, vectorised over vehicles."""
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        s = lane.local_coordinates(vehicle.position)[0]
        xs, ys, vehicles = self._arrays()
        # highway-env's lane.on_lane(margin=1) for a straight lane along x
        along = xs - lane.start[0]
        on_lane = (np.abs(ys - lane.start[1]) <= lane.width_at(s) / 2 + 1.0) & (
            (along >= -lane.VEHICLE_LENGTH) & (along < lane.length + lane.VEHICLE_LENGTH)
        )
        front = rear = None
        best_front = best_rear = None
        for idx in np.flatnonzero(on_lane):
            other = vehicles[idx]
            if other is vehicle:
                continue
            x = along[idx]
            if s <= x and (best_front is None or x <= best_front):
                best_front, front = x, other
            elif x < s and (best_rear is None or x > best_rear):
                best_rear, rear = x, other
        return front, rear
