"""The urban driving env type (highway-env), its privileged expert, the driving recorder and the CLI path."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("highway_env")

import pygame  # noqa: E402
from highway_env.road.road import Road, RoadNetwork  # noqa: E402
from highway_env.vehicle.kinematics import Vehicle  # noqa: E402

from lerobot_primenet.datasets import expert_actor, read_recording_info, record_dataset  # noqa: E402
from lerobot_primenet.datasets.recording import DARTNoise  # noqa: E402
from lerobot_primenet.envs import UrbanDrivingEnv  # noqa: E402
from lerobot_primenet.envs.configuration_urban_driving import PRIVILEGED_FEATURES  # noqa: E402
from lerobot_primenet.envs.urban_corridor import (  # noqa: E402
    AMBER,
    GREEN,
    RED,
    CorridorLane,
    CorridorRoad,
    clearly_apart,
    moving_box,
    should_stop,
)
from lerobot_primenet.envs.urban_driving import (  # noqa: E402
    FORWARD_RANGE_M,
    FORWARD_SCALING,
    FORWARD_SPAN_M,
    LUMINANCE,
    TRAFFIC_LEVELS,
    UrbanCorridorEnv,
    make_urban_driving_env,
)
from lerobot_primenet.experts.driving import DrivingExpert  # noqa: E402

I = {name: i for i, name in enumerate(PRIVILEGED_FEATURES)}  # noqa: E741


def rollout(env, seed, policy, steps=None):
    obs, info = env.reset(seed=seed)
    frames, infos = [obs["pixels"]["top"].copy()], [info]
    done, n = False, 0
    while not done and (steps is None or n < steps):
        obs, _, terminated, truncated, info = env.step(policy(info))
        frames.append(obs["pixels"]["top"].copy())
        infos.append(info)
        done, n = terminated or truncated, n + 1
    return np.stack(frames), infos


def expert_policy(info):
    return DrivingExpert()(info["true_observation"])


def test_same_seed_same_frames_other_seed_other_scene():
    env = make_urban_driving_env(traffic="dense")
    a, _ = rollout(env, 3, expert_policy, steps=40)
    b, _ = rollout(env, 3, expert_policy, steps=40)
    c, _ = rollout(env, 4, expert_policy, steps=40)
    assert a.shape == (41, 64, 128, 1) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("signals, view", [("bars", "top"), ("heads", "top"), ("heads", "forward")])
def test_frames_do_not_show_speed(signals, view):
    env = make_urban_driving_env(traffic="regular", signals=signals, view=view)
    env.reset(seed=0)
    env.vehicle.speed = 0.0
    slow = env.render_frame()
    env.vehicle.speed = 11.0
    fast = env.render_frame()
    assert env.privileged_state()[I["speed"]] == pytest.approx(11.0)  # the state did change
    assert np.array_equal(slow, fast)


def test_frames_do_not_show_steering_unlike_stock_vehicle():
    env = make_urban_driving_env(traffic="empty", scaling=8.0)  # large enough that tyres would be pixels
    env.reset(seed=0)

    def frames_for(vehicle):
        out = []
        for steer in (-0.3, 0.3):
            vehicle.action = {"steering": steer, "acceleration": 0.0}
            out.append(env.render_frame())
        return out

    left, right = frames_for(env.vehicle)
    assert np.array_equal(left, right)
    stock = Vehicle(env.road, env.vehicle.position.copy(), 0.0, 0.0)  # highway-env draws its tyres steered
    env.road.vehicles[env.road.vehicles.index(env.vehicle)] = stock
    env.controlled_vehicles = [stock]
    left, right = frames_for(stock)
    assert not np.array_equal(left, right)


def frames_per_light_state(env, distance: float) -> list[np.ndarray]:
    """The frame (as ints) with the first light ``distance`` m ahead, green, amber and red."""
    env.reset(seed=0)
    light = env.road.lights[0]
    env.vehicle.position[0] = light.x - distance
    frames = []
    for state in (GREEN, AMBER, RED):
        light.state = state
        frames.append(env.render_frame().astype(int))
    return frames


@pytest.mark.parametrize("options", [{}, {"signals": "heads", "view": "forward"}], ids=["top", "forward"])
def test_lights_are_drawn_in_distinct_shades(options):
    shades = frames_per_light_state(make_urban_driving_env(traffic="empty", **options), 20.0)
    assert not np.array_equal(shades[0], shades[1]) and not np.array_equal(shades[1], shades[2])


@pytest.mark.parametrize("lamp_m, most_pixels", [(0.8, 16), (0.4, 4)])
def test_signal_heads_show_the_state_in_a_few_pixels_on_the_verge_and_no_bar(lamp_m, most_pixels):
    from lerobot_primenet.envs.urban_corridor import LANE_WIDTH

    env = make_urban_driving_env(traffic="empty", signals="heads", frame_height=40, signal_lamp_m=lamp_m)
    env.reset(seed=0)
    light = env.road.lights[0]
    env.vehicle.position[0] = light.x - 20.0
    frames = {}
    for state in (GREEN, AMBER, RED):
        light.state = state
        frames[state] = env.render_frame().astype(int)
    changed = np.zeros_like(frames[GREEN], dtype=bool)
    for a in frames.values():
        for b in frames.values():
            changed |= a != b
    assert 0 < changed.sum() <= most_pixels  # a few pixels, not a bar across the lanes
    surface = env._draw((128, 40), env.config["scaling"])
    _, road_top = surface.pos2pix(light.x, -LANE_WIDTH / 2)
    rows = np.nonzero(changed)[0]
    assert rows.max() < road_top  # on the verge, outside the road
    patterns = {state: tuple(frame[changed]) for state, frame in frames.items()}
    assert len(set(patterns.values())) == 3  # red, amber and green heads are told apart
    # the stop line is drawn across the lanes, the same in every state
    x, _ = surface.pos2pix(light.x, 0.0)
    assert (frames[RED][road_top + 1 : road_top + 10, x] >= 250).all()


def test_the_forward_view_sees_the_road_in_perspective():
    env = make_urban_driving_env(traffic="empty", signals="heads", view="forward")
    env.reset(seed=0)
    frame = env.render_frame()
    assert frame.shape == (64, 128) and frame.dtype == np.uint8
    horizon = int(0.3 * 64)
    assert (frame[:horizon] == frame[0, 0]).all()  # sky above the horizon
    # a car ahead covers fewer pixels the farther it is
    from highway_env.vehicle.kinematics import Vehicle as Car

    empty = env.render_frame().astype(int)
    sizes = []
    for distance in (8.0, 16.0, 32.0):
        car = Car(env.road, [env.vehicle.position[0] + distance, env.vehicle.position[1]], speed=0.0)
        env.road.vehicles.append(car)
        sizes.append(int((env.render_frame().astype(int) != empty).sum()))
        env.road.vehicles.remove(car)
    assert sizes[0] > sizes[1] > sizes[2] > 0


def test_the_forward_view_shows_each_signal_head_upright_and_only_there():
    """The light's state changes the three stacked lamps of the upright head and no other pixel (the
    ground under the camera has no flat head painted on the verge)."""
    frames = frames_per_light_state(
        make_urban_driving_env(traffic="empty", signals="heads", view="forward"), 10.0
    )
    changed = (frames[0] != frames[1]) | (frames[1] != frames[2]) | (frames[0] != frames[2])
    rows, cols = np.nonzero(changed)
    height, width = rows.max() - rows.min() + 1, cols.max() - cols.min() + 1
    assert width > 1 and height == 3 * width  # three square lamps, one above the other
    assert changed.sum() == height * width  # one solid head, nothing elsewhere


def test_camera_noise_and_lighting_change_the_frames_and_not_the_route():
    options = {"traffic": "regular", "signals": "heads", "frame_height": 40}
    plain = make_urban_driving_env(**options)
    camera = make_urban_driving_env(**options, pixel_noise_std=8.0, lighting_jitter=0.3)
    a, plain_infos = rollout(plain, 5, expert_policy, steps=10)
    b, camera_infos = rollout(camera, 5, expert_policy, steps=10)
    same_route = [i["true_observation"].tolist() for i in plain_infos]
    assert [i["true_observation"].tolist() for i in camera_infos] == same_route
    assert not np.array_equal(a, b) and b.dtype == np.uint8
    assert np.array_equal(rollout(camera, 5, expert_policy, steps=10)[0], b)  # seeded: reproducible
    # sensor noise: the same scene rendered twice differs, by about the noise's std
    noisy = make_urban_driving_env(**options, pixel_noise_std=8.0)
    noisy.reset(seed=1)
    first, second = noisy.render_frame().astype(float), noisy.render_frame().astype(float)
    assert 6.0 < np.std(first - second) / np.sqrt(2) < 9.0
    # lighting: one gain per route, in [1 - j, 1 + j], scaling the noiseless frame
    lit = make_urban_driving_env(**options, lighting_jitter=0.3)
    gains = []
    for seed in range(4):
        lit.reset(seed=seed)
        plain.reset(seed=seed)
        gains.append(lit._lighting_gain)
        expected = (plain.render_frame() * lit._lighting_gain).clip(0, 255)
        assert np.abs(lit.render_frame() - expected).max() <= 1.0
    assert len(set(gains)) == 4 and all(0.7 <= g <= 1.3 for g in gains)


def test_brake_forever_times_out_and_full_throttle_fails():
    env = make_urban_driving_env(traffic="empty", standstill_limit_s=3.0)
    _, infos = rollout(env, 0, lambda info: np.array([0.0, -1.0]))
    last = infos[-1]
    assert last["outcome"] == "timeout_standstill" and last["timeout"] and not last["is_success"]
    assert last["progress"] == pytest.approx(0.0, abs=0.5) and len(infos) - 1 == 16  # 3 s at 5 Hz, then out

    env = make_urban_driving_env(traffic="regular", light_mode="fixed_cycle")
    failures = 0
    for seed in range(3):
        _, infos = rollout(env, seed, lambda info: np.array([0.0, 1.0]))
        last = infos[-1]
        assert not last["is_success"] or last["red_light_violations"] > 0
        failures += last["collision"] or last["red_light_violations"] > 0
    assert failures == 3


def test_route_time_limit_is_a_timeout():
    env = make_urban_driving_env(traffic="empty", time_limit_s=4.0)
    _, infos = rollout(env, 0, lambda info: np.array([0.0, 0.2]))
    assert infos[-1]["outcome"] == "timeout_route" and len(infos) - 1 == 20


def test_route_summary_tells_a_car_that_stood_still_from_one_out_of_time():
    from lerobot_primenet.tasks.urban_driving import route_summary

    routes = []
    for options, policy in (({"standstill_limit_s": 3.0}, [0.0, -1.0]), ({"time_limit_s": 4.0}, [0.0, 0.2])):
        env = make_urban_driving_env(traffic="empty", **options)
        routes.append(rollout(env, 0, lambda info, a=policy: np.array(a))[1][-1])
    summary = route_summary(routes)
    assert summary["pc_timeout"] == 100.0 and summary["pc_timeout_standstill"] == 50.0


@pytest.mark.parametrize("traffic", TRAFFIC_LEVELS)
def test_expert_completes_routes_with_full_stops(traffic):
    env = make_urban_driving_env(traffic=traffic)
    stops = 0
    for seed in range(3):
        _, infos = rollout(env, 100 + seed, expert_policy)
        last = infos[-1]
        assert last["outcome"] == "success" and last["red_light_violations"] == 0, last
        stops += last["stops"]
    assert stops >= 3  # real stops and restarts, not a free run


def test_expert_holds_the_brake_at_standstill_and_restarts_crisply():
    expert = DrivingExpert()
    state = np.zeros(len(PRIVILEGED_FEATURES), dtype=np.float32)
    state[I["leader_gap"]] = 100.0
    state[I["stop_line_distance"]] = 1.6
    state[I["light_state"]] = RED
    assert expert(state)[1] == -1.0
    state[I["light_state"]] = GREEN
    assert expert(state)[1] > 0.6
    # amber: stop only when it still can
    assert should_stop(AMBER, 30.0, 12.0, 4.0) and not should_stop(AMBER, 10.0, 12.0, 4.0)


def test_vectorised_neighbour_search_matches_highway_env():
    env = make_urban_driving_env(traffic="dense")
    env.reset(seed=1)
    for _ in range(5):
        env.step(expert_policy({"true_observation": env.privileged_state()}))
    road = env.road
    checked = 0
    for vehicle in road.vehicles:
        if vehicle.lane_index is None:
            continue
        for lane_id in range(env.config["lanes"]):
            lane_index = (*vehicle.lane_index[:2], lane_id)
            assert road.neighbour_vehicles(vehicle, lane_index) == Road.neighbour_vehicles(
                road, vehicle, lane_index
            )
            checked += 1
    assert checked > 20


def test_pairs_the_collision_check_skips_are_ones_highway_env_leaves_alone():
    """Random nearby pairs (same lane, side by side, mid lane change, at speed): wherever the quick
    separating-axis test skips a pair, highway-env's own test finds neither a collision nor a coming one."""
    env = make_urban_driving_env(traffic="empty")
    env.reset(seed=0)
    rng, dt = np.random.default_rng(0), 1 / 15
    skipped = checked = 0
    for _ in range(3000):
        a, b = (Vehicle(env.road, [0.0, 0.0]) for _ in range(2))
        for v in (a, b):
            v.position = np.array([300.0 + rng.uniform(0, 10), rng.choice([0.0, 4.0]) + rng.normal(0, 1)])
            v.heading, v.speed = rng.normal(0, 0.15), rng.uniform(0, 20)
        intersecting, will_intersect, _ = a._is_colliding(b, dt)
        if clearly_apart(moving_box(a, dt), moving_box(b, dt)):
            skipped += 1
            assert not intersecting and not will_intersect
        checked += intersecting or will_intersect
    assert skipped > 1000 and checked > 100  # both kinds of pair were drawn


def test_dense_traffic_runs_as_with_highway_envs_collision_check_on_every_close_pair(monkeypatch):
    """The road's collision step with the quick test gives the same routes, bit for bit, as highway-env's
    ``handle_collisions`` on every pair close along x; the ego drives into the traffic to make contacts."""

    def every_close_pair(road, dt):
        order = sorted(road.vehicles, key=lambda v: v.position[0])
        for i, vehicle in enumerate(order):
            for other in order[i + 1 :]:
                if other.position[0] - vehicle.position[0] > 2 * Vehicle.LENGTH:
                    break
                vehicle.handle_collisions(other, dt)

    def states(env):
        return [(*v.position, v.heading, v.speed, v.crashed) for v in env.road.vehicles]

    def drive(seed):
        env = make_urban_driving_env(traffic="dense", signals="heads", view="forward")
        rng = np.random.default_rng(seed)
        frames, info = rollout(env, seed, lambda info: np.array([rng.normal(0, 0.3), 1.0]), steps=150)
        return frames, [i["outcome"] for i in info], states(env)

    runs = [drive(seed) for seed in range(3)]
    monkeypatch.setattr(CorridorRoad, "_collide", every_close_pair)
    assert "collision" in [outcomes[-1] for _, outcomes, _ in runs]
    for seed, (frames, outcomes, final) in enumerate(runs):
        ref_frames, ref_outcomes, ref_final = drive(seed)
        assert np.array_equal(frames, ref_frames) and outcomes == ref_outcomes and final == ref_final


@pytest.mark.parametrize("traffic", ["regular", "dense"])
def test_the_corridor_network_drives_as_highway_envs_straight_road_network(monkeypatch, traffic):
    """The network of :class:`CorridorLane` and :class:`CorridorNetwork` gives the same routes, bit for bit
    (frames, outcomes, every vehicle's final state), as highway-env's own straight road network: the expert
    drives (stops at lights, restarts), the traffic changes lanes."""
    import lerobot_primenet.envs.urban_driving as urban_driving

    def states(env):
        return [(*v.position, v.heading, v.speed, v.crashed, v.lane_index) for v in env.road.vehicles]

    def drive(seed):
        env = make_urban_driving_env(traffic=traffic, signals="heads", view="forward")
        frames, info = rollout(env, seed, expert_policy, steps=250)
        return frames, [i["outcome"] for i in info], states(env)

    runs = [drive(seed) for seed in range(2)]
    monkeypatch.setattr(
        urban_driving,
        "corridor_network",
        lambda lanes, length, speed_limit: RoadNetwork.straight_road_network(
            lanes=lanes, length=length, speed_limit=speed_limit
        ),
    )
    for seed, (frames, outcomes, final) in enumerate(runs):
        ref_frames, ref_outcomes, ref_final = drive(seed)
        assert np.array_equal(frames, ref_frames) and outcomes == ref_outcomes and final == ref_final


def test_a_corridor_lane_runs_along_x():
    with pytest.raises(ValueError, match="along \\+x"):
        CorridorLane([0.0, 0.0], [10.0, 1.0])


def test_forward_view_greys_only_the_pixels_it_samples_as_the_whole_drawing_would_be():
    env = make_urban_driving_env(traffic="dense", signals="heads", view="forward")
    env.reset(seed=2)
    size = (int(FORWARD_RANGE_M * FORWARD_SCALING), int(FORWARD_SPAN_M * FORWARD_SCALING))
    surface = env._draw(size, FORWARD_SCALING, ego_position=0.0, heads=False)
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(0, size[1], (32, 64)), rng.integers(0, size[0], (32, 64))
    rgb = pygame.surfarray.array3d(surface)
    assert np.array_equal(env._grey(surface)[rows, cols], np.dot(rgb[cols, rows], LUMINANCE))


def test_dart_bursts_perturb_the_requested_share_of_steps():
    noise, rng = DARTNoise(std=0.4, fraction=0.1, burst_steps=(2, 6)), np.random.default_rng(0)
    zero = np.zeros(2)
    noisy = np.array([np.any(noise(zero, rng) != 0) for _ in range(20_000)])
    assert noisy.mean() == pytest.approx(0.1, abs=0.02)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, noisy.astype(int), 0])))[::2]
    assert runs.min() >= 2 and np.median(runs) <= 8  # bursts (back-to-back bursts merge)
    assert np.all(DARTNoise(std=0.4)(zero, rng) != 0)  # fraction 1: every step


def test_driving_recording_loads_with_a_frame_history(tmp_path):
    from lerobot.datasets import LeRobotDataset

    env_cfg = UrbanDrivingEnv(traffic="mixed", episode_length=30)
    actor = expert_actor(DrivingExpert())
    record_dataset(
        env_cfg,
        actor,
        "local/drive",
        tmp_path / "a",
        70,
        seed=5,
        action_noise_std=0.4,
        action_noise_fraction=0.1,
    )
    record_dataset(
        env_cfg,
        actor,
        "local/drive",
        tmp_path / "b",
        70,
        seed=5,
        action_noise_std=0.4,
        action_noise_fraction=0.1,
    )
    a = LeRobotDataset(
        "local/drive",
        root=tmp_path / "a",
        delta_timestamps={"observation.images.top": [k / 5 for k in range(-6, 1)]},
    )
    b = LeRobotDataset("local/drive", root=tmp_path / "b")
    assert a.fps == 5 and a.num_episodes == 3 and a.num_frames == 70  # 30 + 30 + 10
    sample = a[31]  # second step of the second episode: five padded frames
    assert sample["observation.images.top"].shape == (7, 1, 64, 128)
    assert sample["observation.images.top_is_pad"].tolist() == [True] * 5 + [False] * 2
    assert a.meta.stats["observation.images.top"]["mean"].shape == (1, 1, 1)
    assert sample["expert.state"].shape == (len(PRIVILEGED_FEATURES),)  # recorded for analysis only
    from lerobot.utils.feature_utils import dataset_to_policy_features

    assert "expert.state" not in dataset_to_policy_features(a.meta.features)
    for i in (0, 45, 69):
        assert np.array_equal(
            a[i]["observation.images.top"][-1].numpy(), b[i]["observation.images.top"].numpy()
        )
        assert np.array_equal(a[i]["action"].numpy(), b[i]["action"].numpy())
    info = read_recording_info(tmp_path / "a")
    assert info["env_type"] == "urban_driving" and info["dart_action_noise"]["fraction"] == 0.1


def test_three_channel_frames_and_blank_state_for_stock_policies():
    """The same grayscale frame in three channels, and a state that is always 0: the layout stock
    policies' torchvision backbones (and Diffusion's / VQ-BeT's required state) take, with no more
    information than the one-channel frame."""
    gray = make_urban_driving_env(traffic="regular")
    stock = make_urban_driving_env(traffic="regular", image_channels=3, blank_state=True)
    cfg = UrbanDrivingEnv(image_channels=3, blank_state=True)
    assert cfg.features["pixels/top"].shape == (64, 128, 3) and cfg.features["agent_pos"].shape == (1,)
    assert cfg.features_map["agent_pos"] == "observation.state"
    assert "agent_pos" not in UrbanDrivingEnv().features
    (g, _), (s, _) = gray.reset(seed=4), stock.reset(seed=4)
    for _ in range(3):
        assert stock.observation_space.contains(s)
        assert s["pixels"]["top"].shape == (64, 128, 3) and (s["pixels"]["top"] == g["pixels"]["top"]).all()
        assert (s["agent_pos"] == 0).all() and "agent_pos" not in g
        g, s = gray.step(np.array([0.0, 1.0]))[0], stock.step(np.array([0.0, 1.0]))[0]


def test_config_errors_name_the_problem():
    with pytest.raises(ValueError, match="traffic"):
        UrbanDrivingEnv(traffic="rush_hour")
    with pytest.raises(ValueError, match="fps"):
        UrbanDrivingEnv(fps=4)
    with pytest.raises(ValueError, match="light_mode"):
        make_urban_driving_env(light_mode="blinking")
    with pytest.raises(ValueError, match="Unknown urban driving option"):
        make_urban_driving_env(lanes_count=3)
    with pytest.raises(ValueError, match="image_channels"):
        UrbanDrivingEnv(image_channels=2)
    with pytest.raises(ValueError, match="image_channels"):
        make_urban_driving_env(image_channels=4)
    with pytest.raises(ValueError, match="env.signals"):
        UrbanDrivingEnv(signals="lamps")
    with pytest.raises(ValueError, match="Unknown signals 'lamps'"):
        make_urban_driving_env(signals="lamps")
    with pytest.raises(ValueError, match="env.view"):
        UrbanDrivingEnv(view="side")
    with pytest.raises(ValueError, match="Unknown view 'side'"):
        make_urban_driving_env(view="side")
    with pytest.raises(ValueError, match="env.signal_lamp_m"):
        UrbanDrivingEnv(signal_lamp_m=0.0)
    with pytest.raises(ValueError, match="env.pixel_noise_std"):
        UrbanDrivingEnv(pixel_noise_std=-1.0)
    with pytest.raises(ValueError, match="env.lighting_jitter"):
        UrbanDrivingEnv(lighting_jitter=1.0)
    with pytest.raises(ValueError, match="lighting_jitter must be in"):
        make_urban_driving_env(lighting_jitter=-0.1)
    env = UrbanCorridorEnv({"traffic": "empty"})
    with pytest.raises(RuntimeError, match="reset"):
        env.reset(seed=0)
        env.outcome = "success"
        env.step(np.zeros(2))


def test_fast_path_windows_equal_lerobot_dataset_on_grayscale_driving_frames(tmp_path):
    import torch
    from lerobot.datasets import LeRobotDataset
    from test_fast_data import assert_same_batch
    from torch.utils.data import default_collate

    from lerobot_primenet.fast_data import InMemoryWindows

    record_dataset(
        UrbanDrivingEnv(episode_length=20), expert_actor(DrivingExpert()), "local/d", tmp_path / "d", 45
    )
    deltas = {"observation.images.top": [k / 5 for k in range(-6, 1)], "action": [0.0, 0.2]}
    reference = LeRobotDataset("local/d", root=tmp_path / "d", delta_timestamps=deltas)
    fast = InMemoryWindows(LeRobotDataset("local/d", root=tmp_path / "d"), deltas)
    indices = [0, 3, 19, 20, 21, 44]
    assert_same_batch(default_collate([reference[i] for i in indices]), fast.batch(torch.tensor(indices)))


def test_recorder_cli_writes_the_stock_policy_layout_and_refuses_it_off_driving(tmp_path):
    from draccus.utils import DecodingError
    from lerobot.datasets import LeRobotDataset

    from lerobot_primenet.datasets.__main__ import main

    root = tmp_path / "stock"
    main(
        [
            "--env.type=urban_driving",
            "--frames=12",
            "--env.image_channels=3",
            "--env.blank_state=true",
            f"--root={root}",
        ]
    )
    dataset = LeRobotDataset("local/stock", root=root)
    assert list(dataset.meta.features["observation.images.top"]["shape"]) == [64, 128, 3]
    assert list(dataset.meta.features["observation.state"]["shape"]) == [1]
    assert read_recording_info(root)["image_channels"] == 3 and read_recording_info(root)["blank_state"]
    with pytest.raises(DecodingError, match="blank_state"):
        main(["--env.type=mujoco_pomdp", "--env.blank_state=true", "--frames=5", f"--root={tmp_path / 'h'}"])
    assert not (tmp_path / "h").exists()
