"""Collision awareness without ROS: the scaling law, the contact-stop latch, distance rows, and the
jog controller with pybullet (in one process)."""
import re

import numpy as np
import pytest

from gesture_hri.robot.collision import (SCALING_LAWS, CollisionGuard, CollisionParameters, ContactStop, Proximity,
                                         ProximityRows, ProximityScaler, allowed_speed, scaling_law)
from gesture_hri.robot.jog_controller import JogCommand, JogController, JogParameters
from gesture_hri.robot.model import load_robot
from gesture_hri.robot.scene import BREAKFAST
from gesture_hri.robot.simulation import BreakfastSim
from gesture_hri.robot.status import ServoCode, halt_reason

BASE, DT = "lbr_iiwa_link_0", 0.004


def scene_pair(distance, obstacle="table", normal=(0.0, 0.0, 1.0)):
    return Proximity("gripper", np.zeros(3), np.asarray(normal, float), distance, obstacle)


@pytest.mark.parametrize("law", SCALING_LAWS[1:])
def test_scaling_laws_run_from_zero_at_the_stop_distance_to_one_at_the_threshold(law):
    x = np.linspace(-0.5, 1.5, 201)
    f = scaling_law(x, law)
    assert f[0] == 0.0 and f[-1] == 1.0 and np.all(np.diff(f) >= -1e-12)
    assert 0.0 < scaling_law(0.5, law) < 1.0


def test_braking_law_allows_the_speed_that_a_constant_deceleration_stops_at_the_stop_distance():
    params = CollisionParameters(collision_deceleration=5.0)
    speeds = allowed_speed(np.array([0.0, 0.01, 0.011, 0.02, 1.0]), 0.01, 0.05, params, 0.25)
    np.testing.assert_allclose(speeds, [0.0, 0.0, np.sqrt(2 * 5.0 * 0.001), 0.25, 0.25])


@pytest.mark.parametrize("changes, reason", [
    ({"scene_collision_stop_distance": 0.05}, "scene_collision_stop_distance"),
    ({"self_collision_stop_distance": -0.01}, "self_collision_stop_distance"),
    ({"collision_scaling_law": "cubic"}, "collision_scaling_law"),
    ({"contact_force_threshold": 0.0}, "contact_force_threshold"),
    ({"collision_check_rate": float("nan")}, "collision_check_rate"),
])
def test_inconsistent_collision_parameters_are_refused_with_the_reason(changes, reason):
    with pytest.raises(ValueError, match=reason):
        CollisionParameters(**changes)


@pytest.mark.parametrize("law", SCALING_LAWS)
def test_closing_motion_is_scaled_to_zero_at_the_stop_distance_and_motion_away_never(law):
    params = CollisionParameters(collision_scaling_law=law)
    rows = np.array([[1.0, 0.0]])  # d_dot = qdot[0]
    closing, away, along = np.array([-0.2, 0.0]), np.array([0.2, 0.0]), np.array([0.0, 0.3])
    scales = []
    for d in (0.2, 0.04, 0.02, 0.0102, 0.01, 0.0):
        scaler = ProximityScaler(params)  # a first check each time: the law alone, no intrusion
        scaler.update([scene_pair(d)], rows)
        scale, index = scaler.scale(closing, DT, 0.25)
        scales.append(scale)
        assert scale * 0.2 * DT <= max(d - 0.01, 0.0) + 1e-12  # one period never passes the stop distance
        assert scaler.scale(away, DT, 0.25) == (1.0, -1) and scaler.scale(along, DT, 0.25) == (1.0, -1)
    assert scales[0] == 1.0 and scales[-2] == scales[-1] == 0.0
    assert all(a >= b for a, b in zip(scales, scales[1:])) and 0 < scales[3] < 1


def test_predicted_distances_follow_the_motion_between_checks():
    scaler = ProximityScaler(CollisionParameters())
    scaler.update([scene_pair(0.03)], np.array([[2.0, 0.0]]))
    scaler.advance(np.array([-0.5, 1.0]), 0.01)
    assert scaler.min_distance == pytest.approx(0.02)


def test_contact_stop_latches_until_a_deliberate_release_or_motion_away():
    stop = ContactStop()
    # the contact point's velocity (x, 0, z) = (qdot[0], 0, qdot[1]); its normal is +z (away: qdot[1] > 0)
    jacobians = np.array([[[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]]])
    assert not stop.observe([scene_pair(-0.001)], jacobians, 5.0, 20.0) and stop.allows(np.array([1.0, 0.0]))
    assert stop.observe([scene_pair(-0.001)], jacobians, 35.0, 20.0) and stop.trips == 1
    np.testing.assert_allclose(stop.rows, [[0.0, 1.0]])
    for qdot in (np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([1.0, 1e-9]), np.zeros(2),
                 np.array([1.0, 0.1])):
        assert not stop.allows(qdot)  # along, into, barely away, nothing (a zero twist), a slide along: held
    stop.release()  # deliberate (the servo's release service)
    assert not stop.active and stop.allows(np.zeros(2))
    # the same contact persisting is acknowledged; twice the force trips again
    assert not stop.observe([scene_pair(-0.001)], jacobians, 40.0, 20.0) and not stop.active
    assert stop.observe([scene_pair(-0.002)], jacobians, 80.0, 20.0) and stop.trips == 2
    assert stop.allows(np.array([0.1, 0.3])) and not stop.active  # motion away (18 degrees off the normal) releases
    assert not stop.observe([], np.zeros((0, 3, 2)), 0.0, 20.0) and stop.acknowledged == 0.0
    assert stop.observe([scene_pair(-0.001)], jacobians, 25.0, 20.0)  # a fresh contact after it had ended


def test_halt_reason_says_why_the_servo_holds_the_robot_until_it_moves_normally_again():
    reason = halt_reason(ServoCode.CONTACT_STOP, "contact force 35 N between gripper and hand")
    assert reason == "CONTACT_STOP: contact force 35 N between gripper and hand"
    assert halt_reason(ServoCode.STALE_COMMAND, "no command", reason) == reason
    assert halt_reason(ServoCode.NO_WARNING, "", reason) == ""
    assert halt_reason(ServoCode.HALT_FOR_COLLISION, "") == "HALT_FOR_COLLISION: " + \
        "At the collision stop distance, motion toward it halted"
    assert halt_reason(99, "unknown code", reason) == reason


@pytest.fixture(scope="module")
def model():
    return load_robot()


def run(controller, sim, linear, steps, angular=(0.0, 0.0, 0.0), t0=0.0):
    """Jog with a constant twist (base frame); returns the steps."""
    out = []
    for k in range(steps):
        now = t0 + k * DT
        step = controller.step(JogCommand(np.asarray(linear, float), np.asarray(angular, float), BASE, now), now, DT)
        sim.step(step.q, step.qdot)
        controller.guard.after_step(step.q)
        out.append(step)
    return out


def at_stop(message, obstacle, stop_mm=10.0):
    """The status message says the gripper halted at the stop distance (within the 0.1 mm hold band) from ``obstacle``."""
    found = re.fullmatch(rf"gripper at ([0-9.]+) mm from {obstacle}", message)
    return bool(found) and stop_mm <= float(found[1]) <= stop_mm + 0.15


def guarded(model, q0=None, jog=None, **collision):
    controller = JogController(model, jog or JogParameters(workspace_min=(0.15, -0.7, -0.5)), q0=q0)
    sim = BreakfastSim(model, q0=controller.q)
    controller.guard = CollisionGuard(model, sim, CollisionParameters(**collision))
    return controller, sim


def distances_at(sim, world, q):
    sim.set_joint_positions(q)
    return {(p.link, p.obstacle): p.distance for p in world.closest_pairs(1.0, 1.0, 0.06)}


def test_distance_rows_match_finite_differences_and_two_collision_libraries_agree(model):
    from gesture_hri.robot.collision_world import FclWorld

    sim = BreakfastSim(model)
    try:
        fcl = FclWorld(model, sim)
        rows = ProximityRows(model, sim.link_frames())
        rng = np.random.default_rng(3)
        for q in (model.home, model.home + rng.normal(scale=0.3, size=model.nq)):
            sim.set_joint_positions(q)
            by_library = [{(p.link, p.obstacle): p for p in world.closest_pairs(1.0, 1.0, 0.06)} for world in (sim, fcl)]
            assert by_library[0].keys() == by_library[1].keys() and len(by_library[0]) > 30
            for key, pair in by_library[0].items():  # pybullet pads each shape by a ~1 mm margin
                assert abs(pair.distance - by_library[1][key].distance) < 0.004, key
            pairs = list(by_library[1].values())
            qdot = rng.normal(scale=0.2, size=model.nq)
            predicted = rows.rows(q, pairs) @ qdot
            ahead, behind = (distances_at(sim, fcl, q + qdot * h) for h in (2e-3, -2e-3))
            # central differences over 2 x 2 ms (GJK's tolerance, 1e-6 m, rules out shorter steps)
            measured = np.array([(ahead[(p.link, p.obstacle)] - behind[(p.link, p.obstacle)]) / 4e-3 for p in pairs])
            np.testing.assert_allclose(predicted, measured, atol=3e-3)
    finally:
        sim.close()


def test_a_jog_into_the_table_halts_at_the_stop_distance_without_touching_it(model):
    controller, sim = guarded(model)
    try:
        steps = run(controller, sim, [0.0, 0.0, -0.25], 600)
        codes = [s.code for s in steps]
        assert ServoCode.DECELERATE_FOR_COLLISION in codes and codes[-1] == ServoCode.HALT_FOR_COLLISION
        assert "gripper" in steps[-1].message and "table" in steps[-1].message
        assert not np.any(steps[-1].qdot) and not sim.contacts(0.06)
        assert controller.guard.scaler.min_distance == pytest.approx(0.01, abs=5e-4)
        # a command along the table is not closing on it: the arm moves again; up is allowed too
        assert np.any(run(controller, sim, [0.0, 0.0, 0.1], 5, t0=3.0)[-1].qdot)
    finally:
        sim.close()


def test_the_arm_slides_along_the_table_at_the_stop_distance(model):
    from test_robot_nodes import reach

    controller, sim = guarded(model, q0=reach(model, np.array([0.45, -0.02, 0.06])))  # clear of the objects
    try:
        run(controller, sim, [0.0, 0.0, -0.1], 400)
        assert controller.guard.scaler.min_distance == pytest.approx(0.01, abs=2e-4)
        for k, along in enumerate(([0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [-0.05, 0.0, 0.0], [0.0, -0.05, 0.0])):
            start = controller.tool_pose.translation.copy()
            run(controller, sim, along, 100, t0=2.0 + k)  # 0.4 s at 0.05 m/s: 2 cm less the ramp
            moved = controller.tool_pose.translation - start
            assert np.dot(moved, along) / 0.05 > 0.012 and abs(moved[2]) < 5e-4, (along, moved)
            assert controller.guard.scaler.min_distance > 0.01 - 1e-6
    finally:
        sim.close()


def test_an_obstacle_in_the_path_halts_the_arm_and_a_contact_needs_a_deliberate_command(model):
    controller, sim = guarded(model)
    try:
        run(controller, sim, [0.0, 0.1, 0.0], 50)
        # beyond the threshold and the query margin: approached, it halts the arm at the stop distance
        sim.add_obstacle("hand", (0.1, 0.1, 0.1), controller.tool_pose.translation + [0.0, 0.2, 0.0])
        controller.guard.check_now()
        steps = run(controller, sim, [0.0, 0.1, 0.0], 1000, t0=1.0)
        assert steps[-1].code == ServoCode.HALT_FOR_COLLISION and at_stop(steps[-1].message, "hand")
        assert not sim.contacts(0.06)
        # a box pushed onto the gripper: contact force -> CONTACT_STOP from the next period on
        assert sim.remove_obstacle("hand") and not sim.remove_obstacle("hand")
        sim.add_obstacle("hand", (0.1, 0.1, 0.1), controller.tool_pose.translation + [0.0, 0.07, 0.05])
        steps = run(controller, sim, [0.1, 0.0, 0.0], 20, t0=4.0)  # along the box, not into it
        assert steps[0].code != ServoCode.CONTACT_STOP  # the contact shows after that period's physics step
        assert {s.code for s in steps[1:]} == {ServoCode.CONTACT_STOP} and not any(np.any(s.qdot) for s in steps[1:])
        assert "between gripper and hand" in steps[-1].message
        held = controller.step(None, 5.0, DT)  # no command: still says why it is held
        assert held.code == ServoCode.CONTACT_STOP
        away = run(controller, sim, [0.0, -0.05, 0.0], 10, t0=5.0)  # away from the box releases it
        assert away[-1].code == ServoCode.NO_WARNING and np.any(away[-1].qdot)
    finally:
        sim.close()


def test_a_jog_along_the_box_it_touches_does_not_release_the_contact_stop(model):
    from test_robot_nodes import reach

    # at this pose the measured contact normal tilts so that +x has a small rate away from the box
    # (~0.4 mm/s of 0.1 m/s): a slide along it, which must not count as moving away
    controller, sim = guarded(model, q0=reach(model, np.array([0.478, -0.033, 0.069])))
    try:
        run(controller, sim, [0.0, 0.0, 0.0], 5)
        sim.add_obstacle("hand", (0.1, 0.1, 0.1), controller.tool_pose.translation + [0.0, 0.07, 0.05])
        controller.guard.check_now()
        steps = run(controller, sim, [0.1, 0.0, 0.0], 60, t0=1.0)
        assert {s.code for s in steps[1:]} == {ServoCode.CONTACT_STOP} and not any(np.any(s.qdot) for s in steps[1:])
        free, free_sim = guarded(model, q0=controller.q.copy())  # what the +x jog would do unheld
        try:
            qdot = run(free, free_sim, [0.1, 0.0, 0.0], 30)[-1].qdot
        finally:
            free_sim.close()
        stop = controller.guard.contact_stop
        assert np.all(stop.rows @ qdot > 0) and not stop.moves_away(qdot)  # a positive rate, but along
        away = run(controller, sim, [0.0, -0.05, 0.0], 10, t0=2.0)  # away from the box: released, it moves
        assert away[-1].code == ServoCode.NO_WARNING and np.any(away[-1].qdot)
    finally:
        sim.close()


def test_an_intrusion_inside_the_threshold_halts_the_arm_at_once_and_frees_it_once_left(model):
    controller, sim = guarded(model)
    try:
        steps = run(controller, sim, [0.0, 0.1, 0.0], 100)
        assert np.linalg.norm(steps[-1].twist[:3]) == pytest.approx(0.1, abs=1e-3)
        # a hand put 2 cm from the gripper (inside the 5 cm threshold) while it moves toward it at 0.1 m/s
        sim.add_obstacle("hand", (0.1, 0.1, 0.1), controller.tool_pose.translation + [0.0, 0.03 + 0.02 + 0.05, 0.0])
        controller.guard.check_now()
        steps = run(controller, sim, [0.0, 0.1, 0.0], 100, t0=1.0)
        speeds = np.array([np.linalg.norm(s.twist[:3]) for s in steps])
        # braking at collision_deceleration from 0.1 m/s: still within 0.1 / 5 = 20 ms and one period
        assert np.all(speeds[int(np.ceil((0.1 / 5.0 + DT) / DT)) + 1:] < 1e-9), speeds[:12]
        assert steps[-1].code == ServoCode.HALT_FOR_COLLISION and "from hand" in steps[-1].message
        gap = min(p.distance for p in sim.closest_pairs(0.1, 0.0, 0.0) if p.obstacle == "hand")
        assert gap > 0.017  # it came no nearer than its braking distance (1 mm), far from the 1 cm stop
        # out of the threshold and back: an approach now, to the stop distance
        run(controller, sim, [0.0, -0.1, 0.0], 300, t0=2.0)
        steps = run(controller, sim, [0.0, 0.1, 0.0], 1000, t0=4.0)
        assert steps[-1].code == ServoCode.HALT_FOR_COLLISION and at_stop(steps[-1].message, "hand")
        # put again under the same name, 2 cm from the gripper: a new intrusion
        run(controller, sim, [0.0, -0.1, 0.0], 300, t0=8.0)
        run(controller, sim, [0.0, 0.1, 0.0], 100, t0=10.0)
        sim.add_obstacle("hand", (0.1, 0.1, 0.1), controller.tool_pose.translation + [0.0, 0.03 + 0.02 + 0.05, 0.0])
        controller.guard.check_now()
        run(controller, sim, [0.0, 0.1, 0.0], 100, t0=10.4)
        assert "hand" in controller.guard.scaler.intrusions
        assert min(p.distance for p in sim.closest_pairs(0.1, 0.0, 0.0) if p.obstacle == "hand") > 0.017
    finally:
        sim.close()


def test_objects_the_arm_approaches_are_not_intrusions_nor_what_a_changed_threshold_brings_in(model):
    from dataclasses import replace

    from test_robot_nodes import reach

    box = BREAKFAST.object("cereal_box")
    grasp = np.asarray(box.position) + np.asarray(box.grasp_point)
    # above the box's grasp point (its grasp pair, not a scene pair), then out of the grasp zone along y
    controller, sim = guarded(model, q0=reach(model, grasp + [0.0, 0.0, 0.04]))
    try:
        start = controller.tool_pose.translation.copy()
        run(controller, sim, [0.0, 0.05, 0.0], 500)
        assert controller.tool_pose.translation[1] - start[1] > 0.08 and not controller.guard.scaler.intrusions
        guard = controller.guard
        guard.params = replace(guard.params, scene_collision_proximity_threshold=0.15)  # the table inside now
        run(controller, sim, [0.0, 0.0, -0.05], 5, t0=3.0)
        assert not guard.scaler.intrusions
    finally:
        sim.close()


def test_an_intrusions_stop_is_never_inside_the_stop_distance():
    from dataclasses import replace

    params = CollisionParameters()
    scaler = ProximityScaler(params)
    rows = np.array([[1.0, 0.0]])
    scaler.update([], np.zeros((0, 2)))  # a first check: nothing near
    scaler.update([scene_pair(0.03, "hand")], rows)  # the hand appears 3 cm away
    scaler.scale(np.array([-0.2, 0.0]), DT, 0.25)  # braking from 0.2 m/s at 5 m/s^2: to rest 4 mm on
    assert {name: list(stops.values()) for name, stops in scaler.intrusions.items()} == {
        "hand": [pytest.approx(0.03 - 0.004 - 1e-4)]}
    scaler.params = replace(params, scene_collision_stop_distance=0.04, scene_collision_proximity_threshold=0.06)
    scaler.update([scene_pair(0.045, "hand")], rows)
    scale, _ = scaler.scale(np.array([-0.2, 0.0]), DT, 0.25)
    assert scale * 0.2 * DT <= 0.045 - 0.04 + 1e-12  # the raised stop distance holds


def test_only_a_deliberate_release_frees_a_contact_stop_not_zero_twists_nor_disabling_the_checks(model):
    from dataclasses import replace

    controller, sim = guarded(model)
    try:
        sim.add_obstacle("hand", (0.1, 0.1, 0.1), controller.tool_pose.translation + [0.0, 0.07, 0.05])
        assert run(controller, sim, [0.1, 0.0, 0.0], 5)[-1].code == ServoCode.CONTACT_STOP
        sim.remove_obstacle("hand")
        # the zero twists that end every motion (the task manager's stop_messages) do not release it
        assert run(controller, sim, [0.0, 0.0, 0.0], 5, t0=1.0)[-1].code == ServoCode.CONTACT_STOP
        guard = controller.guard
        guard.params = replace(guard.params, check_collisions=False)
        held = run(controller, sim, [0.1, 0.0, 0.0], 5, t0=1.1)[-1]
        assert held.code == ServoCode.CONTACT_STOP and not np.any(held.qdot)
        assert guard.release_contact_stop() and not guard.release_contact_stop()  # released once; none left
        guard.params = replace(guard.params, check_collisions=True)
        assert np.any(run(controller, sim, [0.1, 0.0, 0.0], 5, t0=1.2)[-1].qdot)
    finally:
        sim.close()


@pytest.mark.parametrize("grasp_zone, reaches", [(0.06, True), (0.0, False)])
def test_the_gripper_reaches_the_grasp_point_only_through_its_grasp_zone(model, grasp_zone, reaches):
    from test_robot_nodes import reach  # the core controller's jog to a point (no ROS involved)

    box = BREAKFAST.object("cereal_box")
    grasp = np.asarray(box.position) + np.asarray(box.grasp_point)
    controller, sim = guarded(model, q0=reach(model, grasp + [0.0, 0.0, 0.12]), grasp_zone=grasp_zone)
    try:
        run(controller, sim, [0.0, 0.0, -0.1], 600)
        gap = controller.tool_pose.translation[2] - grasp[2]
        # without the zone the gripper halts 1 cm above the box: the operator's 4 mm tolerance is never met
        assert (abs(gap) < 0.002) if reaches else gap > 0.015, gap
        if reaches:
            assert sim.close_gripper() == "cereal_box"
    finally:
        sim.close()


def test_the_shipped_parameter_file_states_the_collision_defaults():
    from dataclasses import asdict

    from gesture_hri.online.params_file import read_node_parameters, shipped_params_file

    servo = read_node_parameters(shipped_params_file("iiwa_sim.yaml"), "iiwa_sim")
    defaults = asdict(CollisionParameters())
    assert {name: servo[name] for name in defaults} == defaults
    assert CollisionParameters(**{name: servo[name] for name in defaults}).check_collisions
