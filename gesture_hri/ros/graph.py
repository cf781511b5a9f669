"""Real nodes as separate processes over DDS on loopback, for tests and benchmarks.

Each test gets its own ROS_DOMAIN_ID so that parallel runs cannot cross-talk, and
discovery stays on loopback. A test-side rclpy context (``Probe``) subscribes or
publishes on the same domain.
"""
import ast
import itertools
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor

from gesture_hri.ros.node_main import STACK_DUMP

REPO = Path(__file__).resolve().parents[2]
_counter = itertools.count()


def fresh_domain_id() -> int:
    """A domain id in 120..219, unique within this process and unlikely to collide across processes."""
    return 120 + (os.getpid() * 13 + next(_counter) * 7) % 100


def first_stamp(log: str, stream: str) -> int | None:
    """The stamp (ns) of the first ``stream`` frame ("glove", "tracker") fusion received (its log line), or None."""
    found = re.search(rf"first {stream} frame: stamp (\d+) ns", log)
    return int(found.group(1)) if found else None


def wait_until(predicate, timeout: float, interval: float = 0.05) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` s have passed; its last value.

    For tests and benchmarks: wait for the event itself, never for a fixed time.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())


def ros_env(domain_id: int) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


class NodeProcesses:
    """Start nodes with ``gesture-hri run NODE --ros-args ...``; each logs to its own file."""

    def __init__(self, domain_id: int, log_dir: Path, prefix=None):
        """``prefix(name)``: the command line each process is started through (its host: gesture_hri.netns)."""
        self.prefix = prefix or (lambda name: [])
        self.env = ros_env(domain_id)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs = {}

    def start(self, name: str, node: str, *ros_args: str, params: dict | None = None):
        cmd = [sys.executable, "-m", "gesture_hri.cli.main", "run", node, "--ros-args", "-r", f"__node:={name}",
               *ros_args]
        for key, value in (params or {}).items():  # after any --params-file: rcl applies them in order, the last wins
            cmd += ["-p", f"{key}:={value}"]
        return self.spawn(name, cmd)

    def spawn(self, name: str, cmd: list, **popen):
        """Start any command as process ``name`` (through ``prefix``), logging to ``<log_dir>/<name>.log``."""
        log = open(self.log_dir / f"{name}.log", "w")
        proc = subprocess.Popen([*self.prefix(name), *cmd], env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                cwd=REPO, **popen)
        self.procs[name] = (proc, log)
        return proc

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text()

    def exit_counters(self, name: str) -> dict:
        """The counters node ``name`` logged when it stopped (its ``... counters at exit: {...}`` line)."""
        lines = [line for line in self.log(name).splitlines() if "counters at exit:" in line]
        if not lines:
            raise AssertionError(f"node {name} logged no counters at exit:\n{self.log(name)[-2000:]}")
        return ast.literal_eval(lines[-1].split("counters at exit:", 1)[1].strip())

    def exited(self) -> str | None:
        """The name of the first process that exited, None while every one runs."""
        return next((name for name, (proc, _) in self.procs.items() if proc.poll() is not None), None)

    def assert_alive(self):
        name = self.exited()
        assert name is None, f"node {name} died (rc={self.procs[name][0].returncode}):\n{self.log(name)[-3000:]}"

    def dead(self) -> str | None:
        """None while every process runs; else one line: the first that exited, its status and last log line."""
        name = self.exited()
        if name is None:
            return None
        lines = [line for line in self.log(name).splitlines() if line.strip()]
        return f"node {name} exited (status {self.procs[name][0].returncode})" + (f": {lines[-1]}" if lines else "")

    def stacks(self, name: str, timeout: float = 5.0) -> str:
        """The end of node ``name``'s log; if it still runs, after it printed every thread's stack (SIGUSR1,
        :mod:`gesture_hri.ros.node_main`): where a process that should have ended hangs."""
        proc, _ = self.procs[name]
        before = len(self.log(name))
        if proc.poll() is None:
            proc.send_signal(signal.SIGUSR1)
            last = {"size": -1}

            def dumped() -> bool:  # the dump has begun and the log stopped growing (it comes in several writes)
                log = self.log(name)
                done = STACK_DUMP in log[before:] and len(log) == last["size"]
                last["size"] = len(log)
                return done or proc.poll() is not None

            wait_until(dumped, timeout, interval=0.1)
        return self.log(name)[max(0, before - 2000):]  # the log's last lines before the dump, then the dump

    def not_ended(self, *names: str) -> str:
        """A report on those of ``names`` still running: each one's log end with its stacks (for an assertion)."""
        running = [name for name in names if self.procs[name][0].poll() is None]
        return "".join(f"\n--- {name} still runs:\n{self.stacks(name)}" for name in running) or " (all ended)"

    def stop(self, name: str, timeout: float = 10.0) -> int:
        proc, log = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.close()
        return proc.returncode

    def stop_all(self):
        for name in list(self.procs):
            self.stop(name)


class Probe:
    """A test-side node in its own context, spun in a background thread."""

    def __init__(self, domain_id: int, name: str = "probe"):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down during spin
                break

    def collect(self, msg_type, topic: str, qos, *, raw: bool = False):
        """Subscribe and return a list that fills with (receive_time_ns, msg) tuples."""
        received = []

        def callback(msg):
            received.append((time.time_ns(), msg))

        self.node.create_subscription(msg_type, topic, callback, qos, raw=raw)
        return received

    def wait_for(self, predicate, timeout: float, interval: float = 0.05) -> bool:
        """:func:`wait_until` while this probe's subscriptions keep filling in the background."""
        return wait_until(predicate, timeout, interval)

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 15.0) -> bool:
        return self.wait_for(lambda: self.node.count_publishers(topic) >= count, timeout)

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)
