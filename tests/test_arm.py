"""Tests of the arm sandbox: kinematics, the controller, contacts, the environment, the data."""

from __future__ import annotations

import itertools

import cv2
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pegtutor.arm import (
    PegArmEnv,
    Recorder,
    collect_transitions,
    run_episode,
)
from pegtutor.arm_control import (
    ArmGeometry,
    WaypointController,
    block_pose,
    dls_solve,
    forward_kinematics,
    hole_waypoints,
    inverse_kinematics,
    jacobian,
)
from pegtutor.arm_sim import ArmSim
from pegtutor.demo import load_truth
from pegtutor.scene import COLORS, default_scene, obstacle_scene
from pegtutor.video import track_object


def overlap_depth(scene, xy: np.ndarray) -> float:
    """How deep (m) the block at ``xy`` sinks into the solid it overlaps most (0 if none)."""
    half = scene.block_size / 2
    deepest = 0.0
    for r in scene.solids():
        dx = min(xy[0] + half - r.x0, r.x1 - (xy[0] - half))
        dy = min(xy[1] + half - r.y0, r.y1 - (xy[1] - half))
        if dx > 0 and dy > 0:
            deepest = max(deepest, min(dx, dy))
    return deepest


# -- kinematics ------------------------------------------------------------------------------
def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 3)
        eps = 1e-6
        numeric = np.column_stack(
            [(block_pose(q + eps * e) - block_pose(q - eps * e)) / (2 * eps) for e in np.eye(3)]
        )
        np.testing.assert_allclose(jacobian(q), numeric, atol=1e-7)


def test_inverse_kinematics_round_trip_and_level():
    scene = default_scene()
    rng = np.random.default_rng(1)
    points = [scene.start_xy, scene.target, *rng.uniform([0.05, 0.45], [0.95, 0.95], (20, 2))]
    for p in points:
        q = inverse_kinematics(p)
        pose = block_pose(q)
        np.testing.assert_allclose(pose[:2], p, atol=1e-12)
        assert abs(np.sin(pose[2])) < 1e-12  # level
        lo, hi = ArmGeometry().elbow_limits
        assert lo <= q[1] <= hi


def test_inverse_kinematics_refuses_unreachable_points():
    with pytest.raises(ValueError, match="out of the arm's reach"):
        inverse_kinematics(np.array([1.5, 1.5]))
    with pytest.raises(ValueError, match="finite"):
        inverse_kinematics(np.array([np.nan, 0.5]))


def test_dls_is_exact_inverse_without_damping_and_bounded_with_it():
    J = np.array([[1.0, 0.0], [0.0, 1e-4]])
    v = np.array([0.1, 0.1])
    np.testing.assert_allclose(dls_solve(J, v, 0.0), [0.1, 1e3])
    assert np.max(np.abs(dls_solve(J, v, 0.01))) < 2.0  # near-singular: rates stay bounded


def test_forward_kinematics_agrees_with_the_simulated_bodies():
    sim = ArmSim()
    rng = np.random.default_rng(2)
    for _ in range(30):
        sim.step(rng.uniform(-0.3, 0.3, 2))
        np.testing.assert_allclose(
            forward_kinematics(sim.q, sim.geometry), sim.joint_positions(), atol=1e-3
        )
        assert abs(sim.block_tilt) < 0.01  # the block is held level


# -- the controller ----------------------------------------------------------------------------
def test_controller_tracks_a_commanded_velocity_in_free_space():
    """After 5 time constants the block moves at the command within 0.01 m/s (2 mm per step)."""
    sim = ArmSim()
    u = np.array([0.15, -0.1])
    sim.step(u)
    # first-order response from rest: v(dt) = u (1 - (1 - h/tau)^substeps)
    expected = u * (1 - (1 - sim.h / sim.controller.response_time) ** sim.substeps)
    np.testing.assert_allclose(sim.block_velocity, expected, atol=0.005)
    for _ in range(4):
        sim.step(u)
    for _ in range(5):
        before = sim.block_xy
        sim.step(u)
        np.testing.assert_allclose(sim.block_velocity, u, atol=0.01)
        np.testing.assert_allclose(sim.block_xy - before, u * sim.dt, atol=0.002)


@pytest.mark.parametrize(
    ("start", "u", "surface"),
    [
        ((0.2, 0.6), (0.0, -0.3), "table left"),
        ((0.1, 0.6), (-0.3, -0.3), "left wall"),
        ((0.9, 0.6), (0.3, 0.0), "right wall"),
        ((0.7, 0.3), (0.0, -0.3), "hole floor"),
        ((0.7, 0.3), (0.3, 0.0), "table right"),
    ],
)
def test_no_tunnelling_under_the_largest_command(start, u, surface):
    scene = default_scene()
    env = PegArmEnv(scene, horizon=25)
    env.reset(options={"start": start})
    touched = set()
    for _ in range(25):
        _, _, _, _, info = env.step(u)
        touched.update(info["block_contacts"])
        assert overlap_depth(scene, info["state"][:2]) < 0.003
    assert surface in touched


def test_driving_into_a_wall_is_reported_as_a_collision():
    env = PegArmEnv(horizon=40)
    env.reset()
    hits = []
    for _ in range(40):
        _, _, _, _, info = env.step([-0.3, 0.0])
        x = info["state"][0]
        # geometry: the block touches the left wall when its left side reaches x = 0
        if x - 0.025 > 0.002:
            assert info["block_contacts"] == []
        elif hits:
            assert info["block_contacts"] == ["left wall"]
        if info["collisions"]:
            hits.append((x, info["impact_impulse"], info["block_contacts"]))
    assert len(hits) == 1  # one impact, then resting contact
    x, impulse, names = hits[0]
    assert names == ["left wall"] and impulse > 0 and abs(x - 0.025) < 0.003
    assert info["n_collisions"] == 1


def test_straight_line_to_the_target_is_stopped_by_the_obstacle():
    target = default_scene().target

    def straight(obs):
        return np.clip(3.0 * (target - obs[:2]), -0.3, 0.3)

    for scene, should_arrive in ((obstacle_scene(), False), (default_scene(), True)):
        env = PegArmEnv(scene, horizon=60)
        obs, _ = env.reset()
        touched = set()
        for _ in range(60):
            obs, _, terminated, _, info = env.step(straight(obs))
            touched.update(info["block_contacts"])
            if terminated:
                break
        assert terminated == should_arrive
        if not should_arrive:
            wall = scene.walls[0]
            assert wall.name in touched
            assert obs[0] <= wall.x0 - scene.block_size / 2 + 0.003  # never passed the wall


@pytest.mark.parametrize("scene", [default_scene(), obstacle_scene()], ids=["default", "wall"])
def test_waypoint_controller_places_the_block_in_the_hole(scene):
    env = PegArmEnv(scene, horizon=80)
    policy = WaypointController(hole_waypoints(scene))
    obs, _ = env.reset(seed=0)
    touched = set()
    for _ in range(80):
        obs, reward, terminated, _, info = env.step(policy(obs))
        touched.update(info["block_contacts"] + info["hand_contacts"])
        if terminated:
            break
    assert terminated and info["in_hole"] and info["at_target"]
    assert np.linalg.norm(obs[:2] - scene.target) < 0.01
    assert touched == {"hole floor"}  # the scripted path clears the wall and the hole's sides
    assert reward > -0.01


# -- the environment ---------------------------------------------------------------------------
# check_env re-creates an environment in its other render modes only through a registry spec;
# PegArmEnv is built directly, not with gymnasium.make, so the checker warns (in raw ANSI
# colour codes) and skips that part. Rendering is tested on its own below.
@pytest.mark.filterwarnings("ignore:.*Not able to test alternative render modes")
def test_env_passes_gymnasium_checker():
    check_env(PegArmEnv(render_mode="rgb_array", obs_noise=0.01, start_noise=0.01).unwrapped)


def test_same_seed_same_trajectory_and_different_seed_differs():
    def run(seed):
        env = PegArmEnv(obs_noise=0.005, start_noise=0.02, horizon=15)
        return collect_transitions(env, None, n_episodes=2, seed=seed)

    a, b, c = run(3), run(3), run(4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.allclose(a.X, c.X)


def test_reward_is_minus_the_saturating_cost():
    env = PegArmEnv(cost_width=0.2)
    env.reset()
    _, reward, _, _, info = env.step([0.2, -0.1])
    d2 = np.sum((info["state"][:2] - env.target) ** 2)
    assert reward == pytest.approx(-(1 - np.exp(-d2 / 0.2**2)), abs=1e-12)
    assert env.cost.cost(env.target_state) == 0.0


def test_observation_noise_has_the_stated_spread():
    env = PegArmEnv(obs_noise=0.01)
    samples = np.array([env.reset(seed=s)[0] for s in range(300)]) - env.start_state
    assert np.std(samples, axis=0) == pytest.approx(np.full(4, 0.01), rel=0.15)


@pytest.mark.parametrize(
    ("action", "error"),
    [
        ([0.1, 0.1, 0.1], ValueError),
        ([[0.1, 0.1]], ValueError),
        ([np.nan, 0.0], ValueError),
        ([np.inf, 0.0], ValueError),
        (["left", "up"], TypeError),
    ],
)
def test_bad_actions_raise(action, error):
    env = PegArmEnv()
    env.reset()
    with pytest.raises(error):
        env.step(action)


def test_out_of_range_actions_are_clipped_and_reported():
    env = PegArmEnv(u_max=0.3)
    env.reset()
    _, _, _, _, info = env.step([5.0, -5.0])
    np.testing.assert_array_equal(info["action"], [0.3, -0.3])


def test_step_before_reset_and_bad_settings_raise():
    with pytest.raises(RuntimeError, match="reset"):
        PegArmEnv().step([0.0, 0.0])
    with pytest.raises(ValueError, match="render_mode"):
        PegArmEnv(render_mode="human")
    with pytest.raises(ValueError, match="horizon"):
        PegArmEnv(horizon=0)
    with pytest.raises(ValueError, match="substeps"):
        PegArmEnv(substeps=2.5)
    with pytest.raises(ValueError, match="u_max"):
        PegArmEnv(u_max=-0.1)
    with pytest.raises(ValueError, match="inside solid"):
        PegArmEnv().reset(options={"start": (0.3, 0.3)})


def test_u_max_is_capped_where_the_simulation_stays_physical():
    from pegtutor.arm import U_MAX_LIMIT

    PegArmEnv(u_max=U_MAX_LIMIT)  # allowed
    with pytest.raises(ValueError, match="u_max must be at most"):
        PegArmEnv(u_max=1.0)


@pytest.mark.slow
@pytest.mark.parametrize("scene", [default_scene(), obstacle_scene()], ids=["default", "wall"])
def test_random_commands_at_the_limit_stay_in_free_space(scene):
    """Random commands held long enough to reach every edge, the ceiling and full reach."""
    from pegtutor.arm import FREE_SPACE_TOL, U_MAX_LIMIT, random_command_excursion

    r = random_command_excursion(scene, U_MAX_LIMIT, steps=300, hold=20, seed=7)
    assert r["overlap"] <= FREE_SPACE_TOL, r
    assert r["crossings"] == 0, r
    # no chatter at full reach: the block is never faster than the largest command (+10 %)
    assert r["speed_ratio"] <= 1.1, r


def test_truncated_at_the_horizon():
    env = PegArmEnv(horizon=3)
    env.reset()
    flags = [env.step([0.0, 0.0])[3] for _ in range(3)]
    assert flags == [False, False, True]


# -- data for learning -------------------------------------------------------------------------
def test_collect_transitions_gives_consistent_arrays():
    env = PegArmEnv(horizon=20)
    data = collect_transitions(env, None, n_episodes=3, seed=0)
    assert data.X.shape == (60, 4) and data.U.shape == (60, 2) and data.X_next.shape == (60, 4)
    assert np.all(np.abs(data.U) <= env.u_max)
    same = data.episode[1:] == data.episode[:-1]
    np.testing.assert_array_equal(data.X[1:][same], data.X_next[:-1][same])
    np.testing.assert_allclose(data.X[data.episode == 1][0], env.start_state, atol=1e-6)
    # physics check (the random walk stays clear of solids): the position moves by about dt
    # times the mean of the two velocities
    trapezoid = env.dt * (data.X[:, 2:] + data.X_next[:, 2:]) / 2
    np.testing.assert_allclose(data.deltas[:, :2], trapezoid, atol=0.004)


def test_collect_transitions_with_a_policy_resets_it():
    scene = default_scene()
    env = PegArmEnv(scene, horizon=80)
    policy = WaypointController(hole_waypoints(scene))
    data = collect_transitions(env, policy, n_episodes=2, seed=0)
    ends = [data.X_next[data.episode == k][-1] for k in (0, 1)]
    for end in ends:  # both episodes reach the target: the controller was reset in between
        assert np.linalg.norm(end[:2] - scene.target) < 0.02


# -- pictures and recordings -----------------------------------------------------------------
def test_render_draws_the_block_where_it_is():
    env = PegArmEnv(render_mode="rgb_array")
    env.reset()
    frame = env.render()
    w, h = env.camera.size
    assert frame.shape == (h, w, 3) and frame.dtype == np.uint8
    u, v = np.round(env.camera.world_to_pixel(env.state[:2])).astype(int)
    assert tuple(frame[v, u]) == COLORS["block"]


def test_recorder_writes_a_video_whose_block_matches_the_trajectory(tmp_path):
    env = PegArmEnv(horizon=12)
    env.reset()
    rec = Recorder()
    rec.add(env)
    for _ in range(12):
        u = np.array([0.3, -0.1])
        env.step(u)
        rec.add(env, u)
    video, npz = rec.save(tmp_path / "demo.mp4")
    truth = load_truth(npz)
    assert truth["world"].shape == (13, 2) and truth["camera"].size == (320, 290)
    cap = cv2.VideoCapture(str(video))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    assert len(frames) == 13
    target = np.array(COLORS["block"][::-1], dtype=float)  # BGR
    for frame, pix in zip(frames, truth["pixels"], strict=True):
        mask = np.linalg.norm(frame.astype(float) - target, axis=2) < 40
        ys, xs = np.nonzero(mask)
        np.testing.assert_allclose([xs.mean(), ys.mean()], pix, atol=1.5)
    assert (tmp_path / "demo.csv").read_text().count("\n") == 14
    with pytest.raises(ValueError, match="mp4"):
        rec.save(tmp_path / "demo.avi")


def test_a_sandbox_recording_goes_through_the_demo_tracker(tmp_path):
    scene = default_scene()
    env = PegArmEnv(scene, horizon=60)
    obs, _ = env.reset()
    policy = WaypointController(hole_waypoints(scene))
    rec = Recorder()
    rec.add(env)
    for _ in range(45):
        u = policy(obs)
        obs, _, terminated, _, _ = env.step(u)
        rec.add(env, u)
        if terminated:
            break
    video, npz = rec.save(tmp_path / "sandbox.mp4")
    truth = load_truth(npz)
    track = track_object(video, truth["init_box"], progress=False)
    world = truth["camera"].pixel_to_world(track)
    assert np.all(np.isfinite(track))
    assert np.max(np.linalg.norm(world - truth["world"], axis=1)) < 0.01  # within 1 cm


def test_run_episode_keeps_observations_actions_and_infos_aligned():
    env = PegArmEnv(horizon=8)
    ep = run_episode(env, lambda obs: np.array([0.3, 0.0]), seed=0)
    assert ep.observations.shape == (9, 4) and ep.actions.shape == (8, 2)
    assert len(ep.infos) == 8 and len(ep.rewards) == 8
    for obs, info, reward in zip(ep.observations[1:], ep.infos, ep.rewards, strict=True):
        np.testing.assert_allclose(obs, info["state"], atol=1e-6)  # no noise: obs is the state
        assert reward == pytest.approx(-info["cost"])
    # a constant command moves the block right at (almost) that speed after the lag
    assert ep.observations[-1, 2] == pytest.approx(0.3, abs=0.01)


def test_start_noise_has_the_stated_spread():
    env = PegArmEnv(start_noise=0.02)
    starts = np.array([env.reset(seed=s)[0][:2] for s in range(300)]) - env.scene.start_xy
    assert np.std(starts, axis=0) == pytest.approx([0.02, 0.02], rel=0.15)
    assert np.abs(starts.mean(axis=0)).max() < 0.004


def test_waypoint_controller_clips_and_advances():
    ctrl = WaypointController([[0.0, 0.0], [1.0, 0.0]], speed=0.3, gain=3.0, tol=0.02)
    np.testing.assert_allclose(ctrl(np.array([0.05, 0.0, 0, 0])), [-0.15, 0.0])
    np.testing.assert_allclose(ctrl(np.array([0.01, 0.0, 0, 0])), [0.3, 0.0])  # next one
    np.testing.assert_allclose(ctrl(np.array([0.99, 0.0, 0, 0])), [0.03, 0.0])  # holds the last
    ctrl.reset()
    assert ctrl.index == 0
    with pytest.raises(ValueError, match="waypoints"):
        WaypointController([1.0, 2.0])


@pytest.mark.parametrize("scene", [default_scene(), obstacle_scene()], ids=["default", "wall"])
def test_hole_waypoints_give_a_collision_free_polyline(scene):
    w = hole_waypoints(scene)
    np.testing.assert_allclose(w[-1], scene.target)
    t = np.linspace(0, 1, 200)[:, None]
    path = np.concatenate([a + t * (b - a) for a, b in itertools.pairwise(w)])
    assert not np.any(scene.block_collides(path[:-1]))  # the last point rests on the floor


def test_collect_transitions_works_on_any_box_environment():
    from pegtutor.puck import PuckEnv

    env = PuckEnv(max_steps=10)
    data = collect_transitions(env, None, n_episodes=2, seed=1)
    assert data.X.shape == (20, 4) and data.U.shape == (20, 2)
    same = data.episode[1:] == data.episode[:-1]
    np.testing.assert_array_equal(data.X[1:][same], data.X_next[:-1][same])
    assert np.all(data.U >= env.action_space.low) and np.all(data.U <= env.action_space.high)


def test_plot_transitions_keeps_colour_for_the_components():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import to_rgb

    from pegtutor.arm import plot_transitions

    data = collect_transitions(PegArmEnv(horizon=5), None, n_episodes=3, seed=0)
    axes = plot_transitions(data)
    paths = [to_rgb(line.get_color()) for line in axes[0].get_lines()]
    assert len(paths) == 3 and all(r == g == b for r, g, b in paths)  # episodes in grey
    for ax in axes[1:]:
        x, y = (to_rgb(line.get_color()) for line in ax.get_lines())
        assert x != y and to_rgb("tab:orange") == y  # orange is the y component, nothing else
    assert "u_y" in axes[2].get_xlabel()  # the axis names both components
