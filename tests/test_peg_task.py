"""The peg task's rules (pegtutor.peg_task) against the arm's own physics, and PILCO's generic
default that reads none of them."""

import numpy as np

from pegtutor.arm import PegArmEnv
from pegtutor.arm_control import WaypointController, hole_waypoints
from pegtutor.peg_task import success, trial_outcome, wall_contacts
from pegtutor.pilco.agent import _success
from pegtutor.pilco.trial import TrialRecord
from pegtutor.scene import default_scene


def scripted_trial(scene, steps=80):
    env = PegArmEnv(scene, horizon=steps)
    policy = WaypointController(hole_waypoints(scene))
    obs, _ = env.reset(seed=0)
    states, infos = [obs], []
    for _ in range(steps):
        obs, _, terminated, _, info = env.step(policy(obs))
        states.append(obs)
        infos.append(info)
        if terminated:
            break
    return np.array(states), infos


def test_success_is_at_rest_on_the_target_in_the_hole():
    scene = default_scene()
    states, infos = scripted_trial(scene)
    end = states[-1]
    # independent of the env's flags: the geometry and the speed of the final state
    at_rest = np.linalg.norm(end[2:4]) <= PegArmEnv(scene).rest_speed
    on_target = np.linalg.norm(end[:2] - scene.target) <= PegArmEnv(scene).target_tol
    assert bool(scene.block_in_hole(end[:2])) and at_rest and on_target
    assert success(infos) and not success(infos[:5]) and not success([])
    assert wall_contacts(scene)(infos) == 0  # the scripted path touches only the hole's floor
    rec = TrialRecord(0, "policy", 0.0, None, None, success(infos), 0, 0, 0.0, states.tolist())
    assert trial_outcome(rec, scene) == "success: at rest on the target"


def test_pilco_default_success_reads_only_the_environments_own_flag():
    assert _success([{"success": True}]) and not _success([{"success": False}])
    # task-specific keys mean nothing to the generic loop
    assert not _success([{"at_target": True, "in_hole": True}])
    assert not _success([])
