"""Hosts on one machine: Linux network namespaces on a private subnet, joined through a bridge, and link faults.

Each host (sensor, recognition, robot) is a network namespace with one veth
link to a bridge in a fourth namespace (the LAN switch); every address is in one
private test subnet, so DDS traffic between them never reaches the machine's own
namespace or interfaces. Every name starts with ``ghri<pid>`` (the pid of the
process that owns the topology), so a topology whose owner died can be found and
removed (:func:`stale_tags`; a reused pid is told apart by its start time). Needs root (CAP_NET_ADMIN) and iproute2.

The plan (:class:`Topology`) builds plain ``ip`` / ``tc`` command lines and is
tested without root; :func:`run_commands` applies them. Faults on a host's link:
down / up at the bridge port (a pulled cable: both directions cut, carrier lost),
a bandwidth limit with a bounded queue (``tc tbf`` on the host's outgoing side).
Packet loss needs ``netem`` (or the ``gact`` action), which this kernel lacks:
:func:`missing_qdiscs` reports it. CLI: ``python -m gesture_hri.netns
check|setup|cleanup|map|fault`` (used by scripts/run_hosts.sh).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import psutil

from gesture_hri.processes import process_alive

PREFIX = "ghri"
HOSTS = ("sensor", "recognition", "robot")
NODE_HOSTS = {
    "glove_driver": "sensor", "tracker_driver": "sensor", "recorder": "sensor",
    "fusion": "recognition", "segmentation": "recognition", "sg_classifier": "recognition",
    "dg_classifier": "recognition", "decision": "recognition",
    "task_manager": "robot", "iiwa_sim": "robot", "monitor": "robot",
    "operator": "sensor",  # run_pipeline.sh --operator: the simulated person wears the sensors
}
"""Which host runs each process of the graph. The monitor runs on the robot host: what the robot did (tool
poses stamped by iiwa_sim, the twists as the robot received them, the final scene image) stays complete when the
robot's link fails, which is what the faults are about; decisions and ground truth reach it over the LAN."""

DDS_ENV = {
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
    # Fast DDS would use shared memory between participants it sees on the same machine (/dev/shm is shared
    # by the namespaces): UDP only, so every message crosses the links.
    "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
}
"""Environment of every process inside a host namespace."""

_TAG = re.compile(rf"^{PREFIX}(\d+)([a-z]?)$")


class NetnsError(RuntimeError):
    """A namespace command failed (its command line and stderr in the message)."""


@dataclass(frozen=True)
class Topology:
    """Names and addresses of one run's hosts; ``tag`` = ``ghri<pid>[letter]`` makes them unique per run."""

    tag: str
    subnet: str = "10.213.7"  # /24; private, and only inside the namespaces
    hosts: tuple = HOSTS

    def __post_init__(self):
        if not _TAG.match(self.tag):
            raise ValueError(f"topology tag {self.tag!r}: expected {PREFIX}<pid>[a-z]")
        if not re.fullmatch(r"10\.\d{1,3}\.\d{1,3}", self.subnet):
            raise ValueError(f"subnet {self.subnet!r}: expected 10.X.Y (a private /24)")

    @classmethod
    def for_process(cls, pid: int | None = None, suffix: str = "", **kw) -> "Topology":
        return cls(f"{PREFIX}{os.getpid() if pid is None else pid}{suffix}", **kw)

    @property
    def bridge_ns(self) -> str:
        return f"{self.tag}-lan"

    @property
    def bridge(self) -> str:
        return f"{self.tag}br"

    def netns(self, host: str) -> str:
        self._check(host)
        return f"{self.tag}-{host}"

    def host_link(self, host: str) -> str:
        """The host's own end of its link (inside its namespace)."""
        return f"{self.tag}h{self.hosts.index(self._check(host))}"

    def bridge_port(self, host: str) -> str:
        """The switch's end of the host's link (inside the bridge namespace)."""
        return f"{self.tag}p{self.hosts.index(self._check(host))}"

    def address(self, host: str) -> str:
        return f"{self.subnet}.{10 + self.hosts.index(self._check(host))}"

    def namespaces(self) -> list[str]:
        return [self.bridge_ns] + [self.netns(h) for h in self.hosts]

    def _check(self, host: str) -> str:
        if host not in self.hosts:
            raise ValueError(f"unknown host {host!r}: one of {list(self.hosts)}")
        return host

    def setup_commands(self) -> list[list[str]]:
        """Create the namespaces, the bridge and one veth link per host, addresses and routes."""
        br = self.bridge_ns
        cmds = [["ip", "netns", "add", ns] for ns in self.namespaces()]
        cmds += [["ip", "-n", br, "link", "add", self.bridge, "type", "bridge"],
                 # flood multicast (SPDP discovery) to every port; no IGMP querier on this LAN
                 ["ip", "-n", br, "link", "set", self.bridge, "type", "bridge", "mcast_snooping", "0"],
                 ["ip", "-n", br, "link", "set", self.bridge, "up"]]
        for host in self.hosts:
            ns, link, port = self.netns(host), self.host_link(host), self.bridge_port(host)
            cmds += [["ip", "-n", ns, "link", "add", link, "type", "veth", "peer", "name", port, "netns", br],
                     ["ip", "-n", br, "link", "set", port, "master", self.bridge],
                     ["ip", "-n", br, "link", "set", port, "up"],
                     ["ip", "-n", ns, "addr", "add", f"{self.address(host)}/24", "dev", link],
                     ["ip", "-n", ns, "link", "set", link, "up"],
                     ["ip", "-n", ns, "link", "set", "lo", "up"],
                     ["ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", link]]
        return cmds

    def cleanup_commands(self) -> list[list[str]]:
        """Delete the namespaces (their veth ends, and so the links, go with them)."""
        return [["ip", "netns", "del", ns] for ns in self.namespaces()]

    def link_commands(self, host: str, up: bool) -> list[list[str]]:
        """The host's cable in or out (at the switch port: the host sees its carrier go, both directions cut)."""
        return [["ip", "-n", self.bridge_ns, "link", "set", self.bridge_port(host), "up" if up else "down"]]

    def throttle_commands(self, host: str, rate_kbit: float, queue_bytes: int, burst_bytes: int = 4096
                          ) -> list[list[str]]:
        """Limit what ``host`` sends to ``rate_kbit`` kbit/s with a ``queue_bytes`` queue (tbf); beyond: dropped."""
        if rate_kbit <= 0 or queue_bytes <= 0 or burst_bytes <= 0:
            raise ValueError("rate, queue and burst must be > 0")
        dev = ["dev", self.host_link(host)]
        return [["tc", "-n", self.netns(host), "qdisc", "replace", *dev, "root", "tbf", "rate", f"{rate_kbit:g}kbit",
                 "burst", str(int(burst_bytes)), "limit", str(int(queue_bytes))]]

    def unthrottle_commands(self, host: str) -> list[list[str]]:
        return [["tc", "-n", self.netns(host), "qdisc", "del", "dev", self.host_link(host), "root"]]

    def exec_prefix(self, host: str) -> list[str]:
        """Run a command on ``host``: its namespace and the DDS environment of the namespaces."""
        return ["ip", "netns", "exec", self.netns(host), "env", *(f"{k}={v}" for k, v in DDS_ENV.items())]


def process_hosts(groups=()) -> dict:
    """:data:`NODE_HOSTS` plus each composed group (``run_pipeline.sh --composed``: a GroupSpec's name and
    nodes) on the host of its nodes; a group whose nodes are planned for different hosts is an error."""
    hosts = dict(NODE_HOSTS)
    for group in groups:
        members = {node.name: host_of(node.name) for node in group.nodes}
        if len(set(members.values())) != 1:
            raise ValueError(f"group {group.name!r} spans hosts {members}: a process runs on one host")
        hosts[group.name] = next(iter(members.values()))
    return hosts


def host_of(name: str, mapping: dict | None = None) -> str:
    """The host that runs process ``name`` of the graph (a clear error for one no host is planned for)."""
    mapping = NODE_HOSTS if mapping is None else mapping
    if name not in mapping:
        raise ValueError(f"no host for {name!r}: add it to gesture_hri.netns.NODE_HOSTS")
    return mapping[name]


def is_root() -> bool:
    return os.geteuid() == 0


def unavailable_reason() -> str | None:
    """Why namespaces cannot be built here (None: they can)."""
    if sys.platform != "linux":
        return "network namespaces need Linux"
    if not is_root():
        return "network namespaces need root (CAP_NET_ADMIN); run as root"
    if shutil.which("ip") is None or shutil.which("tc") is None:
        return "iproute2 (ip, tc) is not installed"
    return None


def run_commands(cmds, check: bool = True) -> list[str]:
    """Run each command; raise :class:`NetnsError` on the first failure (``check``), else return the errors."""
    errors = []
    for cmd in cmds:
        result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode != 0:
            error = f"{' '.join(cmd)}: {result.stderr.strip() or f'exit status {result.returncode}'}"
            if check:
                raise NetnsError(error)
            errors.append(error)
    return errors


def existing_namespaces() -> list[str]:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def setup(topology: Topology) -> Topology:
    """Build the topology; on any failure remove what was built and raise."""
    try:
        run_commands(topology.setup_commands())
    except NetnsError:
        cleanup(topology)
        raise
    return topology


def cleanup(topology: Topology) -> list[str]:
    """Remove every namespace of the topology that exists (others left alone); the errors, if any."""
    present = set(existing_namespaces())
    return run_commands([c for c in topology.cleanup_commands() if c[-1] in present], check=False)


NETNS_DIR = Path("/run/netns")  # where `ip netns add` puts a namespace's file (its mtime: when it was made)


def namespace_created(ns: str) -> float | None:
    """Wall time (epoch s) namespace ``ns`` was created, None if unknown."""
    try:
        return (NETNS_DIR / ns).stat().st_mtime
    except OSError:
        return None


def owner_alive(pid: int, created: float | None) -> bool:
    """Whether process ``pid`` is the one that made a namespace at ``created``: alive and started before
    it (a pid reused by a later process is not the owner)."""
    if not process_alive(pid):
        return False
    if created is None:
        return True
    try:
        return psutil.Process(pid).create_time() <= created + 1.0  # create_time's resolution: a clock tick
    except psutil.Error:
        return False


def stale_tags(namespaces, created=namespace_created) -> list[str]:
    """Tags of topologies whose owner process is gone (left by a SIGKILLed run): only ``ghri<pid>`` names.
    ``created(ns)`` gives each namespace's creation time, so that a reused pid does not keep them."""
    tags = set()
    for ns in namespaces:
        tag = ns.split("-", 1)[0]
        match = _TAG.match(tag)
        if match and "-" in ns and not owner_alive(int(match.group(1)), created(ns)):
            tags.add(tag)
    return sorted(tags)


def missing_qdiscs(names=("netem", "tbf")) -> list[str]:
    """The qdiscs of ``names`` this kernel cannot create (tried on a veth in a scratch namespace)."""
    ns, missing = f"{PREFIX}{os.getpid()}q-probe", []
    run_commands([["ip", "netns", "add", ns]])
    try:
        run_commands([["ip", "-n", ns, "link", "add", "probe0", "type", "veth", "peer", "name", "probe1"]])
        for name in names:
            extra = {"tbf": ["rate", "1mbit", "burst", "4096", "limit", "4096"], "netem": ["loss", "1%"]}.get(name, [])
            if run_commands([["tc", "-n", ns, "qdisc", "add", "dev", "probe0", "root", name, *extra]], check=False):
                missing.append(name)
            else:
                run_commands([["tc", "-n", ns, "qdisc", "del", "dev", "probe0", "root"]], check=False)
    finally:
        run_commands([["ip", "netns", "del", ns]], check=False)
    return missing


def link_counters(topology: Topology, host: str) -> dict:
    """tx/rx packets and drops of the host's link, from its own side (/sys of its namespace)."""
    out = subprocess.run(["ip", "-n", topology.netns(host), "-s", "-j", "link", "show", topology.host_link(host)],
                         capture_output=True, text=True, check=True).stdout
    import json

    stats = json.loads(out)[0]["stats64"]
    qdisc = subprocess.run(["tc", "-n", topology.netns(host), "-s", "-j", "qdisc", "show", "dev",
                            topology.host_link(host)], capture_output=True, text=True).stdout
    qdisc_drops = sum(q.get("drops", 0) for q in json.loads(qdisc or "[]"))
    return {"tx_packets": stats["tx"]["packets"], "rx_packets": stats["rx"]["packets"],
            "tx_dropped": stats["tx"]["dropped"], "qdisc_dropped": qdisc_drops}


def real_interfaces() -> list[str]:
    """The machine's own interfaces other than loopback (in this process's namespace)."""
    return sorted(n for n in os.listdir("/sys/class/net") if n != "lo")


class RealInterfaceWatch:
    """Count packets on the machine's own non-loopback interfaces that belong to the test LAN.

    A packet socket (AF_PACKET, all protocols) sees every frame sent or received on
    every interface of this namespace; counted are IPv4 frames to or from the test
    subnet and any UDP datagram carrying RTPS (DDS), whatever its addresses: a
    process that leaked out of its namespace shows up either way. Loopback is left
    out (the other graphs of this machine use it). Root only; use as a context manager.
    """

    def __init__(self, subnet: str):
        self.subnet = [int(x) for x in subnet.split(".")]
        self.count = 0
        self.seen = 0
        self.examples: list[str] = []
        self._sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x0003))
        self._sock.settimeout(0.1)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="real-interface-watch", daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def _run(self):
        while not self._stop.is_set():
            try:
                frame, addr = self._sock.recvfrom(65535)
            except (socket.timeout, OSError):
                continue
            if addr[0] == "lo":
                continue
            self.seen += 1
            if self.matches(frame, self.subnet):
                self.count += 1
                if len(self.examples) < 5:
                    self.examples.append(f"{addr[0]}: {frame[:64].hex()}")

    @staticmethod
    def matches(frame: bytes, subnet) -> bool:
        """An Ethernet frame of the test LAN: IPv4 from/to ``subnet`` (/24), or UDP with an RTPS payload."""
        if len(frame) < 34 or frame[12:14] != b"\x08\x00":
            return False
        ip = frame[14:]
        src, dst = list(ip[12:15]), list(ip[16:19])
        if src == list(subnet) or dst == list(subnet):
            return True
        header = (ip[0] & 0x0F) * 4
        return ip[9] == 17 and ip[header + 8:header + 12] == b"RTPS"


def _main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gesture_hri.netns", description=__doc__.split("\n")[0])
    parser.add_argument("--tag", help="topology tag ghri<pid>[a-z] (default: ghri<parent pid>)")
    sub = parser.add_subparsers(dest="cmd", required=True)
    sub.add_parser("check", help="exit 0 if namespaces can be built here, else print why and exit 4")
    sub.add_parser("setup", help="build the hosts (removing topologies left by dead runs first)")
    sub.add_parser("cleanup", help="remove the hosts")
    p = sub.add_parser("map", help="print NAME=NETNS for every process of the graph (its groups included), "
                                   "then the namespaces' DDS environment")
    p.add_argument("--pipeline", default=None, help="pipeline file whose groups to place (default params/pipeline.yaml)")
    p = sub.add_parser("fault", help="a fault on a host's link")
    p.add_argument("host", choices=HOSTS)
    p.add_argument("action", choices=("down", "up", "throttle", "unthrottle"))
    p.add_argument("--rate-kbit", type=float, default=200.0)
    p.add_argument("--queue-bytes", type=int, default=8192)
    args = parser.parse_args(argv)
    if args.cmd == "check":
        reason = unavailable_reason()
        if reason:
            print(reason)
            return 4
        return 0
    topology = Topology(args.tag) if args.tag else Topology.for_process(os.getppid())
    try:
        if args.cmd == "setup":
            for tag in stale_tags(existing_namespaces()):
                cleanup(Topology(tag))
            setup(topology)
            print(" ".join(f"{h}={topology.netns(h)}:{topology.address(h)}" for h in topology.hosts))
        elif args.cmd == "cleanup":
            for error in cleanup(topology):
                print(f"netns: {error}", file=sys.stderr)
        elif args.cmd == "map":
            from gesture_hri.pipeline.config import PipelineConfigError, load_pipeline

            try:
                groups = load_pipeline(args.pipeline).groups
            except PipelineConfigError as exc:
                raise ValueError(str(exc)) from None
            print(" ".join(f"{name}={topology.netns(host)}" for name, host in process_hosts(groups).items()))
            print(" ".join(f"{k}={v}" for k, v in DDS_ENV.items()))
        elif args.action in ("down", "up"):
            run_commands(topology.link_commands(args.host, args.action == "up"))
        elif args.action == "throttle":
            run_commands(topology.throttle_commands(args.host, args.rate_kbit, args.queue_bytes))
        else:
            run_commands(topology.unthrottle_commands(args.host))
    except (NetnsError, ValueError) as exc:
        print(f"netns: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(_main())
