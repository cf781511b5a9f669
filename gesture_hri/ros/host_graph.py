"""Nodes on separate hosts (network namespaces, gesture_hri.netns) as separate processes, for tests and benchmarks.

:class:`HostGraph` builds a topology, starts nodes and probes on their hosts
(:class:`~gesture_hri.ros.graph.NodeProcesses` through the host's ``ip netns exec``
prefix), injects faults on links, and removes everything on :meth:`close`.
Probes (:mod:`gesture_hri.ros.host_probe`) report events as JSON lines, read
here into :attr:`ProbeProcess.events`.
"""
from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

from gesture_hri import netns
from gesture_hri.ros.graph import NodeProcesses, wait_until


class ProbeProcess:
    """A host_probe process: its events (dicts, in arrival order) and, with ``--feed``, :meth:`feed`."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.events: list[dict] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        for line in self.proc.stdout:
            try:
                self.events.append(json.loads(line))
            except ValueError:
                pass  # a log line, not an event

    def of(self, event: str, since_ns: int = 0, key: str = "rx") -> list[dict]:
        return [e for e in list(self.events) if e["ev"] == event and e.get(key, 0) >= since_ns]

    def feed(self, label: str) -> None:
        self.proc.stdin.write(label + "\n")
        self.proc.stdin.flush()


class HostGraph:
    """One topology and the processes on its hosts; ``hosts``: process name -> host (default netns.NODE_HOSTS)."""

    def __init__(self, log_dir: Path, domain_id: int, hosts: dict | None = None, suffix: str = ""):
        reason = netns.unavailable_reason()
        if reason:
            raise netns.NetnsError(reason)
        self.hosts = dict(netns.NODE_HOSTS if hosts is None else hosts)
        self.topology = netns.setup(netns.Topology.for_process(suffix=suffix))
        self.nodes = NodeProcesses(domain_id, log_dir, prefix=self.prefix)
        self.probes: dict[str, ProbeProcess] = {}

    def prefix(self, name: str) -> list[str]:
        return self.topology.exec_prefix(netns.host_of(name, self.hosts))

    def start(self, name: str, node: str, *ros_args: str, params: dict | None = None):
        return self.nodes.start(name, node, *ros_args, params=params)

    def probe(self, name: str, *options: str) -> ProbeProcess:
        """Start a host_probe as process ``name`` (on ``hosts[name]``) with ``--feed`` / ``--watch``."""
        proc = subprocess.Popen([*self.prefix(name), sys.executable, "-u", "-m", "gesture_hri.ros.host_probe",
                                 *options], env=self.nodes.env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=open(self.nodes.log_dir / f"{name}.log", "w"), text=True, bufsize=1)
        self.probes[name] = ProbeProcess(proc)
        return self.probes[name]

    def fault(self, host: str, cmds) -> tuple[int, int]:
        """Apply fault commands to ``host``'s link; (wall ns before, after) the commands ran."""
        before = time.time_ns()
        netns.run_commands(cmds)
        return before, time.time_ns()

    def link(self, host: str, up: bool) -> tuple[int, int]:
        return self.fault(host, self.topology.link_commands(host, up))

    def kill_host(self, host: str) -> list[str]:
        """SIGKILL every process on ``host`` (a host that lost power); the names killed."""
        killed = []
        for name, (proc, _) in self.nodes.procs.items():
            if self.hosts.get(name) == host and proc.poll() is None:
                proc.kill()
                killed.append(name)
        for name, probe in self.probes.items():
            if self.hosts.get(name) == host and probe.proc.poll() is None:
                probe.proc.kill()
                killed.append(name)
        for name in killed:
            proc = self.nodes.procs[name][0] if name in self.nodes.procs else self.probes[name].proc
            proc.wait(timeout=10)
        return killed

    def close(self) -> None:
        for probe in self.probes.values():
            if probe.proc.poll() is None:
                probe.proc.terminate()
        for probe in self.probes.values():
            try:
                probe.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                probe.proc.kill()
        self.nodes.stop_all()
        netns.cleanup(self.topology)

    def wait_for(self, predicate, timeout: float) -> bool:
        return wait_until(predicate, timeout)


class Feeder:
    """Publish ``label`` through a ``--feed`` probe every ``period`` s in a thread while :attr:`on` is set."""

    def __init__(self, probe: ProbeProcess, label: str, period: float):
        self.probe, self.label, self.period = probe, label, period
        self.on = threading.Event()
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._closed.is_set():
            if self.on.is_set():
                try:
                    self.probe.feed(self.label)
                except (BrokenPipeError, ValueError):  # its host was killed
                    return
            time.sleep(self.period)  # the feed's own rate: an operator renewing a held gesture

    def close(self):
        self._closed.set()
        self._thread.join(timeout=2.0)


def jog_outage_trial(graph: HostGraph, feeder: Feeder, watch: ProbeProcess, host: str, outage_s: float,
                     stale_timeout_s: float, feed_during_outage: bool, quiet_s: float = 1.0,
                     timeout: float = 20.0) -> dict:
    """A jog, then ``host``'s link down for ``outage_s`` and up again; what the robot did, from the robot host.

    ``halt_ms``: link down (before the command) -> the tool-pose sample from which it stayed still until the
    link came back (None: it did not, or it was not moving when the link went down, ``moving_at_down``);
    ``late_twists``: twists that arrived after the link came back already older than ``stale_timeout_s``
    (the reliable backlog) and ``moved_on_late``: whether the robot moved before the watcher received the
    first fresh one (an estimate: the watcher gets a burst later than the servo does);
    ``late_decisions``: decisions that arrived after the link came back, published before it;
    ``resume_ms``: link up -> the first twist (or, when the feed stopped, decision) received after it;
    ``first_fresh_ms``: -> the first twist younger than the stale timeout; ``moving_again_ms``: -> the robot moves.
    """
    result = {"outage_s": outage_s}
    start = time.time_ns()
    feeder.on.set()
    if not graph.wait_for(lambda: watch.of("motion", start) and watch.of("motion", start)[-1]["moving"]
                          and len(watch.of("twist", watch.of("motion", start)[-1]["rx"])) >= 10, timeout):
        raise RuntimeError("the robot did not start jogging")
    down, _ = graph.link(host, up=False)
    motion = watch.of("motion")
    result["moving_at_down"] = bool(motion and motion[-1]["moving"])  # a starved servo may pause on its own
    graph.wait_for(lambda: [e for e in watch.of("motion", down, key="stamp") if not e["moving"]], timeout)
    # the outage itself (a fixed length is the experiment); without feed_during_outage the operator lets go
    # quiet_s before the link returns, so that everything queued is older than that when it arrives
    if not feed_during_outage:
        _sleep_until(down + int((outage_s - quiet_s) * 1e9))
        feeder.on.clear()
    _sleep_until(down + int(outage_s * 1e9))
    fed_before_up = [e["id"] for e in graph.probes["feed"].of("fed", 0, key="stamp")]
    up, _ = graph.link(host, up=True)
    during = [e for e in watch.of("motion", down, key="stamp") if e["stamp"] < up]
    halt = during[-1] if during and not during[-1]["moving"] else None  # the last stop of the outage
    result["halt_ms"] = (halt["stamp"] - down) * 1e-6 if halt and result["moving_at_down"] else None
    result["still_before_up"] = bool(halt) or (not during and not result["moving_at_down"])
    resumed = (lambda: watch.of("twist", up)) if feed_during_outage else (lambda: watch.of("decision", up))
    graph.wait_for(resumed, timeout)
    if feed_during_outage:  # the jog goes on: the robot moves again
        graph.wait_for(lambda: any(e["moving"] for e in watch.of("motion", up, key="stamp")), timeout)
    elif fed_before_up:  # the backlog arrives (its newest decision last), then what it does: 1 s watched
        graph.wait_for(lambda: any(e["id"] == fed_before_up[-1] for e in watch.of("decision", up)), timeout)
        graph.wait_for(lambda: any(e["moving"] for e in watch.of("motion", up, key="stamp")), 1.0)
    feeder.on.clear()
    after = watch.of("twist", up)
    fresh = [e for e in after if e["rx"] - e["stamp"] <= stale_timeout_s * 1e9]
    result["resume_ms"] = (resumed()[0]["rx"] - up) * 1e-6 if resumed() else None
    result["first_fresh_ms"] = (fresh[0]["rx"] - up) * 1e-6 if fresh else None
    result["late_twists"] = sum(1 for e in after if e["rx"] - e["stamp"] > stale_timeout_s * 1e9)
    first_fresh = fresh[0]["rx"] if fresh else None
    moved = [e for e in watch.of("motion", up, key="stamp") if e["moving"]]
    result["moved_after_up"] = bool(moved)
    result["moving_again_ms"] = (moved[0]["stamp"] - up) * 1e-6 if moved else None
    result["moved_on_late"] = bool(moved and (first_fresh is None or moved[0]["rx"] < first_fresh))
    result["late_decisions"] = sum(1 for e in watch.of("decision", up) if e["id"] in set(fed_before_up))
    stamps = [e["stamp"] for e in watch.of("twist", start)]
    result["duplicate_twists"] = len(stamps) - len(set(stamps))
    ids = [e["id"] for e in watch.of("decision", start)]
    result["duplicate_decisions"] = len(ids) - len(set(ids))
    return result


def _sleep_until(wall_ns: int) -> None:
    remaining = (wall_ns - time.time_ns()) * 1e-9
    if remaining > 0:
        time.sleep(remaining)
