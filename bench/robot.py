"""Benchmark of the robot side, each number printed next to its target.

    .venv/bin/python bench/robot.py [--commands 100000] [--sequences 10000] [--no-ros] [--domain 42]

1. one jog-controller step (IK + all limits) while tracking, and over the adversarial run;
2. real-time control loop at 250 Hz (controller + pybullet step, sleep-scheduled, no ROS);
3. violations (joint position, joint velocity, workspace) over N random / adversarial commands;
4. halt time after the command goes stale (no command, or an old stamp);
5. tracking error of commanded versus achieved tool velocity (forward kinematics);
6. decision -> robot starts moving, stop decision -> robot still, and no command -> robot still
   (stale halt), over ROS (iiwa_sim + task_manager as processes);
7. collision checks: cost of one check (pybullet closest points, the servo's, against hpp-fcl via
   Pinocchio), and fuzzed jog sequences aimed at the table, the objects and the arm itself with
   random intrusions (in one process: controller + guard + pybullet): collisions, minimum
   distances, halt time after an intrusion and after a contact.
"""
import argparse
import copy
import os
import subprocess
import sys
import time

import numpy as np
import pinocchio as pin
import pybullet as pb

from gesture_hri.robot.collision import CollisionGuard
from gesture_hri.robot.jog_controller import JogCommand, JogController, JogParameters
from gesture_hri.robot.model import load_robot
from gesture_hri.robot.simulation import BreakfastSim

DT = 0.004
BASE, TOOL = "lbr_iiwa_link_0", "tool0"


def line(name, value, target, ok):
    print(f"{name:<52} {value:<28} target {target:<18} {'OK' if ok else 'MISSED'}")


def bench_step_time(model):
    controller = JogController(model)
    times = []
    for k in range(5000):
        twist = np.array([0.05 * np.sin(k * 0.01), 0.05 * np.cos(k * 0.01), 0.0])
        command = JogCommand(twist, np.array([0.0, 0.0, 0.1]), BASE if k % 2 else TOOL, k * DT)
        t = time.perf_counter()
        controller.step(command, k * DT, DT)
        times.append(time.perf_counter() - t)
    times = np.asarray(times[100:]) * 1e3
    line("IK step while tracking, median / mean / p99",
         f"{np.median(times):.3f} / {times.mean():.3f} / {np.percentile(times, 99):.3f} ms",
         "<= 0.2 ms", np.median(times) <= 0.2)


def bench_realtime(model, seconds=5.0, collisions=True):
    controller = JogController(model)
    sim = BreakfastSim(model, time_step=DT)
    if collisions:
        controller.guard = CollisionGuard(model, sim)
    periods, misses, loads = [], 0, []
    start = time.perf_counter()
    next_tick, last = start, None
    k = 0
    while time.perf_counter() - start < seconds:
        now = time.perf_counter()
        if last is not None:
            periods.append(now - last)
        last = now
        t = time.perf_counter()
        step = controller.step(JogCommand(np.array([0.0, 0.05 * np.sin(k * 0.004), 0.0]), np.zeros(3), BASE,
                                          now - start), now - start, DT)
        sim.step(step.q, step.qdot)
        if collisions:
            controller.guard.after_step(step.q)
        loads.append(time.perf_counter() - t)
        k += 1
        next_tick += DT
        if time.perf_counter() > next_tick:
            misses += 1
        time.sleep(max(0.0, next_tick - time.perf_counter()))
    sim.close()
    rate = len(periods) / sum(periods)
    loads = np.asarray(loads) * 1e3
    what = "controller + collision guard + pybullet" if collisions else "controller + pybullet, no collision checks"
    line(f"control loop rate ({what})", f"{rate:.1f} Hz", "250 Hz", abs(rate - 250) < 5)
    line("  work per period mean / max", f"{loads.mean():.3f} / {loads.max():.3f} ms", "< 4 ms", loads.max() < 4)
    line("  overrun periods", f"{misses} of {k}", "0", misses == 0)


def bench_violations(model, n_commands, seed=0):
    params = JogParameters()
    controller = JogController(model, params)
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(params.workspace_min), np.asarray(params.workspace_max)
    violations = {"joint position": 0, "joint velocity": 0, "workspace": 0}
    codes = {}
    now, command, times = 0.0, None, []
    for k in range(n_commands):
        if k % 100 == 0:  # hold a random direction for a while: drives into the limits
            lin, ang = rng.normal(size=3), rng.normal(size=3)
            lin *= rng.uniform(0, 0.5) / np.linalg.norm(lin)
            ang *= rng.uniform(0, 2.0) / np.linalg.norm(ang)
            frame = (BASE, TOOL)[rng.integers(2)]
        r = rng.random()
        if r < 0.01:
            command = JogCommand(np.array([np.nan, 0, 0]), ang, frame, now)
        elif r < 0.02:
            command = JogCommand(lin * 1e3, ang, frame, now)
        elif r < 0.03:
            command = JogCommand(lin, ang, "world", now)
        elif r < 0.04:
            command = JogCommand(lin, ang, frame, now - 1.0)
        elif r < 0.06:
            pass  # no new command this period
        else:
            command = JogCommand(lin, ang, frame, now)
        q0 = controller.q.copy()
        t = time.perf_counter()
        step = controller.step(command, now, DT)
        times.append(time.perf_counter() - t)
        now += DT
        codes[step.code.name] = codes.get(step.code.name, 0) + 1
        violations["joint position"] += bool(np.any(step.q < model.lower) or np.any(step.q > model.upper))
        violations["joint velocity"] += bool(np.any(np.abs(step.q - q0) > model.max_velocity * DT * (1 + 1e-9)))
        p = controller.tool_pose.translation
        violations["workspace"] += bool(np.any(p < lo - 1e-9) or np.any(p > hi + 1e-9))
    total = sum(violations.values())
    line(f"violations over {n_commands} random/adversarial commands", str(violations), "0", total == 0)
    times = np.asarray(times) * 1e3
    line("  IK step over that run, mean / p99 / max", f"{times.mean():.3f} / {np.percentile(times, 99):.3f} / "
         f"{times.max():.2f} ms", "(limits active)", True)
    print(f"  status counts: {codes}")


def bench_halt(model):
    params = JogParameters()
    results = {}
    for case in ("no command", "old stamp"):
        controller = JogController(model, params)
        now = 0.0
        for _ in range(150):
            controller.step(JogCommand(np.array([0.25, 0, 0]), np.zeros(3), BASE, now), now, DT)
            now += DT
        last_command, stale_at = now - DT, now - DT + params.incoming_command_timeout
        if case == "old stamp":
            stale_at = now
        stop = None
        for _ in range(200):
            stamp = last_command if case == "no command" else now - 0.5
            step = controller.step(JogCommand(np.array([0.25, 0, 0]), np.zeros(3), BASE, stamp), now, DT)
            if stop is None and not np.any(step.qdot):
                stop = now
            now += DT
        results[case] = (stop - stale_at, stop - last_command)
    for case, (after_stale, after_last) in results.items():
        line(f"halt after stale ({case}), from 0.25 m/s", f"{after_stale * 1e3:.0f} ms after stale "
             f"({after_last * 1e3:.0f} ms after last)", "<= 100 ms", after_stale <= 0.1)


def bench_tracking(model):
    worst = 0.0
    for frame in (BASE, TOOL):
        for axis in range(6):
            controller = JogController(model)
            twist = np.zeros(6)
            twist[axis] = 0.1 if axis < 3 else 0.5
            for k in range(100):
                controller.step(JogCommand(twist[:3], twist[3:], frame, k * DT), k * DT, DT)
            errors = []
            for k in range(100, 200):
                before = controller.tool_pose.copy()
                controller.step(JogCommand(twist[:3], twist[3:], frame, k * DT), k * DT, DT)
                after = controller.tool_pose
                achieved = np.concatenate([(after.translation - before.translation) / DT,
                                           pin.log3(after.rotation @ before.rotation.T) / DT])
                rotation = before.rotation if frame == TOOL else np.eye(3)
                commanded = np.concatenate([rotation @ twist[:3], rotation @ twist[3:]])
                errors.append(np.linalg.norm(achieved - commanded) / np.linalg.norm(commanded))
            worst = max(worst, max(errors))
    line("tracking error |v_achieved - v_cmd| / |v_cmd|, 12 jogs", f"{worst * 100:.3f} % (worst)", "<= 5 %",
         worst <= 0.05)


def _halt_ms(moving, t_ns) -> float:
    """ms from ``t_ns`` to the last joint state after it that still moved (0 if none did)."""
    after = [t for t, v in moving if t > t_ns and v > 1e-9]
    return (after[-1] - t_ns) * 1e-6 if after else 0.0


def bench_decision_latency(domain, repeats=10):
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from gesture_hri_msgs.msg import GestureDecision
    from sensor_msgs.msg import JointState

    from gesture_hri.ros import qos
    from gesture_hri.ros.time import from_ns

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    procs = [subprocess.Popen([sys.executable, "-m", "gesture_hri.cli.main", "run", name], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for name in ("iiwa_sim", "task_manager")]
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rclpy.init()
    node = rclpy.create_node("bench_robot")
    moving = []
    node.create_subscription(JointState, "/joint_states",
                             lambda m: moving.append((time.time_ns(), max(abs(v) for v in m.velocity))), qos.SENSOR)
    pub = node.create_publisher(GestureDecision, "/gesture/decision", qos.RELIABLE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and (pub.get_subscription_count() == 0 or len(moving) < 50):
            rclpy.spin_once(node, timeout_sec=0.05)
        latencies, stop_halts = [], []
        for i in range(repeats):
            label = ("SG2", "SG3")[i % 2]
            t0 = time.time_ns()
            pub.publish(GestureDecision(label=label))
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.001)
                started = [t for t, v in moving if t > t0 and v > 1e-9]
                if started:
                    latencies.append((started[0] - t0) * 1e-6)
                    break
            t_stop = time.time_ns()
            pub.publish(GestureDecision(label="SG1"))
            end = time.monotonic() + 0.6  # the jog would last jog_hold_time (0.6 s): a later halt is not the stop's
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.01)
            stop_halts.append(_halt_ms(moving, t_stop))
        lat = np.asarray(latencies)
        line("decision -> robot moving (ROS, 2 processes), median / max",
             f"{np.median(lat):.1f} / {lat.max():.1f} ms ({len(lat)}/{repeats})", "<= 20 ms",
             len(lat) == repeats and np.median(lat) <= 20)
        halts = np.asarray(stop_halts)
        line("stop decision -> robot still (ROS), median / max", f"{np.median(halts):.1f} / {halts.max():.1f} ms",
             "<= 100 ms", halts.max() <= 100)
        # Stale halt: commands straight to iiwa_sim (task_manager is silent after its stop messages).
        twist_pub = node.create_publisher(TwistStamped, "/servo/twist_cmd", qos.RELIABLE)
        stale_halts = []
        for i in range(repeats):
            twist = TwistStamped()
            twist.header.frame_id = BASE
            twist.twist.linear.y = 0.05 if i % 2 == 0 else -0.05
            end = time.monotonic() + 0.3
            while time.monotonic() < end:
                twist.header.stamp = from_ns(time.time_ns())
                twist_pub.publish(twist)
                rclpy.spin_once(node, timeout_sec=0.02)
            last_sent = time.time_ns()
            end = time.monotonic() + 0.6
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.01)
            stale_halts.append(_halt_ms(moving, last_sent))
        halts = np.asarray(stale_halts)
        line("no command -> robot still (ROS, stale halt), median / max",
             f"{np.median(halts):.1f} / {halts.max():.1f} ms", "<= 150 ms", halts.max() <= 150)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for proc in procs:
            proc.terminate()
            proc.wait(10)


def bench_collision_cost(model, n=300, seed=0):
    """One check (closest pairs + distance rows) at random joint positions: pybullet against hpp-fcl."""
    from gesture_hri.robot.collision_world import FclWorld

    sim = BreakfastSim(model, time_step=DT)
    rng = np.random.default_rng(seed)
    configurations = [np.clip(model.home + rng.normal(scale=0.4, size=model.nq), model.lower + 0.05, model.upper - 0.05)
                      for _ in range(n)]
    costs = {}
    for name, world in (("pybullet getClosestPoints", sim), ("hpp-fcl (Pinocchio computeDistances)", FclWorld(model, sim))):
        guard = CollisionGuard(model, world)
        for k, q in enumerate(configurations):
            sim.set_joint_positions(q)
            guard.before_step(q, k * 1.0)
        costs[name] = guard.check_seconds / guard.checks * 1e3
    sim.close()
    for name, ms in costs.items():
        line(f"collision check, {name}, mean", f"{ms:.3f} ms ({n} configurations)", "<= 0.5 ms", ms <= 0.5)


def _aimed_twist(rng, controller, sim):
    """A jog toward the table, a scene object or one of the arm's own links (with some rotation)."""
    tool = controller.tool_pose.translation
    kind = rng.choice(["table", "object", "self"])
    if kind == "table":
        target = tool + np.array([*rng.normal(scale=0.1, size=2), -0.5])
    elif kind == "object":
        target = sim.object_pose(rng.choice(list(sim.bodies)))[0] + rng.normal(scale=0.03, size=3)
    else:
        link = rng.integers(0, 5)
        target = np.asarray(pb.getLinkState(sim.robot, int(link), physicsClientId=sim.client)[0])
    direction = (target - tool) / max(np.linalg.norm(target - tool), 1e-9)
    angular = rng.normal(scale=0.3, size=3) if rng.random() < 0.3 else np.zeros(3)
    return kind, direction * rng.uniform(0.05, 0.25), angular


def bench_collision_fuzz(model, sequences, seed=0, steps=150):
    """Jog sequences (0.6 s each, chained) aimed at obstacles, with intrusions; see the module docstring."""
    params = JogParameters(workspace_min=(-0.7, -0.7, -0.3))
    controller = JogController(model, params)
    sim = BreakfastSim(model, time_step=DT, q0=controller.q)
    guard = controller.guard = CollisionGuard(model, sim)
    rows = guard.proximity_rows
    rng = np.random.default_rng(seed)
    collisions = {"scene": 0, "self": 0}
    min_distance = {"scene": np.inf, "self": np.inf}
    closest = {"scene": None, "self": None}
    intrusion_halts, contact_halts, kinds = [], [], {}
    now = 0.0
    start = time.perf_counter()
    for n in range(sequences):
        kind, linear, angular = _aimed_twist(rng, controller, sim)
        kinds[kind] = kinds.get(kind, 0) + 1
        intrusion = None
        if rng.random() < 0.3:  # a cube appears ahead of the gripper (inside the threshold) or onto it
            onto, size = rng.random() < 0.3, rng.uniform(0.04, 0.1)
            # centre: beyond the gripper's radius, a gap (1.5-4 cm, or none) and the cube's bounding sphere
            gap = 0.0 if onto else rng.uniform(0.015, 0.04)
            ahead = linear / np.linalg.norm(linear) * (model.spec.tool_radius + gap + size * np.sqrt(3) / 2)
            sim.add_obstacle("intrusion", (size, size, size), controller.tool_pose.translation + ahead)
            guard.check_now()  # as iiwa_sim does on its set_obstacle service
            body = sim.obstacles["intrusion"]
            if any(pb.getClosestPoints(body, other, 0.0, physicsClientId=sim.client)
                   for name, other in sim.scene_bodies().items() if name != "intrusion"):
                sim.remove_obstacle("intrusion")  # it would fling a scene object (at the arm): not a test of the arm
            else:  # ahead of the tool point may still cut the gripper or a link higher up: then it is pushed onto it
                gap = min((p.distance for p in sim.closest_pairs(0.1, 0.0, 0.0) if p.obstacle == "intrusion"),
                          default=1.0)
                # one placed beyond the threshold (the gripper is wider than its tool point) is approached, not intruding
                intrusion = {"placed": now, "braking": None, "halted": None, "onto": gap < 0.015,
                             "inside": gap < guard.params.scene_collision_proximity_threshold}
        pending_contact = None
        for k in range(steps):
            checks = guard.checks
            step = controller.step(JogCommand(linear, angular, BASE, now), now, DT)
            if pending_contact is not None:  # tripped after the last period: this one is still, or moves away
                away = pending_contact.moves_away(step.qdot)
                contact_halts.append(DT if not step.qdot.any() or away else np.inf)
            sim.step(step.q, step.qdot)
            trips = guard.contact_stop.trips
            guard.after_step(step.q)
            if guard.contact_stop.trips > trips:
                pending_contact = copy.copy(guard.contact_stop)  # the latch as it tripped (motion away releases it)
            else:
                pending_contact = None
            pushed_onto = "intrusion" if intrusion and intrusion["onto"] else None  # measured as contact halts
            touching = [c for c, _ in sim.contacts(guard.params.grasp_zone) if c.obstacle != pushed_onto]
            touching += [p for p in guard.scaler.pairs if p.kind == "self" and p.distance <= 0]
            if touching and np.any(step.qdot):
                fast = rows.point_speeds(step.q, touching, step.qdot) > 0.02
                for pair in np.asarray(touching, object)[fast]:
                    collisions[pair.kind] += 1
            # measured this period (at each check, 100 Hz), not predicted; contacts count as collisions above
            for pair in guard.scaler.pairs if guard.checks > checks else ():
                if pair.kind != "grasp" and pair.obstacle != pushed_onto and pair.distance < min_distance[pair.kind]:
                    min_distance[pair.kind], closest[pair.kind] = pair.distance, f"{pair.link} - {pair.obstacle}"
            if intrusion and intrusion["halted"] is None:
                if intrusion["braking"] is None and guard.limiting is not None and guard.limiting.obstacle == "intrusion":
                    intrusion["braking"] = now
                closing = [-(r @ step.qdot) for r, p in zip(guard.scaler.rows, guard.scaler.pairs)
                           if p.obstacle == "intrusion"]
                if (closing and max(closing) <= 0.02) or guard.contact_stop.active:
                    intrusion["halted"] = now + DT
            now += DT
        if intrusion:
            sim.remove_obstacle("intrusion")
            guard.check_now()
            if intrusion["halted"] is not None and not intrusion["onto"] and intrusion["inside"]:
                intrusion_halts.append((intrusion["halted"] - intrusion["placed"],
                                        intrusion["halted"] - (intrusion["braking"] or intrusion["placed"])))
        controller.step(JogCommand(np.zeros(3), np.zeros(3), BASE, now), now, DT)  # the stop gesture: a halt
        guard.release_contact_stop()  # ... and the release of a contact stop it may have left latched
        now += DT
        if n % 20 == 19:  # back home now and then, so that the arm does not stay folded in a corner
            controller.reset(model.home)
            sim.set_joint_positions(model.home)
            for obj in sim.scene.objects:
                pb.resetBasePositionAndOrientation(sim.bodies[obj.name], obj.position, (0, 0, 0, 1),
                                                   physicsClientId=sim.client)
    wall = time.perf_counter() - start
    sim.close()
    line(f"collisions over {sequences} fuzzed jog sequences (contact at > 0.02 m/s)", str(collisions), "0",
         sum(collisions.values()) == 0)
    print(f"  sequences aimed at: {kinds}; {sequences * steps} control periods in {wall:.0f} s wall")
    line("  minimum distance reached, scene / self", f"{min_distance['scene'] * 1e3:.1f} / "
         f"{min_distance['self'] * 1e3:.1f} mm", "> 0 (stop 10 / 5 mm)", min(min_distance.values()) > 0)
    print(f"  closest pairs: {closest}")
    halts = np.asarray(intrusion_halts).reshape(-1, 2) * 1e3
    if halts.size:  # the arm goes on to the stop distance: from the intrusion's appearance that takes longer
        line("  intrusion inside the threshold -> closing <= 0.02 m/s, median / max", f"{np.median(halts[:, 0]):.0f} / "
             f"{halts[:, 0].max():.0f} ms ({len(halts)}, {int(np.sum(halts[:, 0] > 50))} above 50 ms)", "<= 50 ms",
             halts[:, 0].max() <= 50)
        line("  ... from its first limiting the speed (braking), median / max", f"{np.median(halts[:, 1]):.0f} / "
             f"{halts[:, 1].max():.0f} ms", "<= 50 ms", halts[:, 1].max() <= 50)
    contact = np.asarray(contact_halts) * 1e3
    if contact.size:
        line("  halt after a contact above the force threshold, max", f"{contact.max():.0f} ms ({contact.size} stops)",
             "<= 4 ms (1 period)", contact.max() <= DT * 1e3 + 1e-9)
    line("  collision check cost over the run, mean", f"{guard.check_seconds / guard.checks * 1e3:.3f} ms "
         f"({guard.checks} checks)", "<= 0.5 ms", guard.check_seconds / guard.checks <= 5e-4)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=int, default=100_000)
    parser.add_argument("--sequences", type=int, default=10_000, help="fuzzed jog sequences of the collision run")
    parser.add_argument("--no-ros", action="store_true", help="skip the decision-latency run over ROS")
    parser.add_argument("--domain", type=int, default=42, help="ROS_DOMAIN_ID of the latency run")
    args = parser.parse_args()
    model = load_robot()
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    bench_step_time(model)
    bench_tracking(model)
    bench_halt(model)
    bench_realtime(model)
    bench_realtime(model, collisions=False)
    bench_violations(model, args.commands)
    bench_collision_cost(model)
    bench_collision_fuzz(model, args.sequences)
    if not args.no_ros:
        bench_decision_latency(args.domain)


if __name__ == "__main__":
    main()
