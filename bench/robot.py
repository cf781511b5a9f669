"""Benchmark of the robot side, each number printed next to its target.

    .venv/bin/python bench/robot.py [--commands 100000] [--no-ros] [--domain 42]

1. one jog-controller step (IK + all limits) while tracking, and over the adversarial run;
2. real-time control loop at 250 Hz (controller + pybullet step, sleep-scheduled, no ROS);
3. violations (joint position, joint velocity, workspace) over N random / adversarial commands;
4. halt time after the command goes stale (no command, or an old stamp);
5. tracking error of commanded versus achieved tool velocity (forward kinematics);
6. decision -> robot starts moving, stop decision -> robot still, and no command -> robot still
   (stale halt), over ROS (iiwa_sim + task_manager as processes).
"""
import argparse
import os
import subprocess
import sys
import time

import numpy as np
import pinocchio as pin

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


def bench_realtime(model, seconds=5.0):
    controller = JogController(model)
    sim = BreakfastSim(model, time_step=DT)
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
        loads.append(time.perf_counter() - t)
        k += 1
        next_tick += DT
        if time.perf_counter() > next_tick:
            misses += 1
        time.sleep(max(0.0, next_tick - time.perf_counter()))
    sim.close()
    rate = len(periods) / sum(periods)
    loads = np.asarray(loads) * 1e3
    line("control loop rate (controller + pybullet, real time)", f"{rate:.1f} Hz", "250 Hz", abs(rate - 250) < 5)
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=int, default=100_000)
    parser.add_argument("--no-ros", action="store_true", help="skip the decision-latency run over ROS")
    parser.add_argument("--domain", type=int, default=42, help="ROS_DOMAIN_ID of the latency run")
    args = parser.parse_args()
    model = load_robot()
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    bench_step_time(model)
    bench_tracking(model)
    bench_halt(model)
    bench_realtime(model)
    bench_violations(model, args.commands)
    if not args.no_ros:
        bench_decision_latency(args.domain)


if __name__ == "__main__":
    main()
