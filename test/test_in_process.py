"""In-process delivery in a group (gesture_hri/ros/in_process.py, run-group --intra-process).

- when it can be used (the environment check, pure);
- a group of three nodes with a process outside it: every message of the group reaches
  the group's subscribers exactly once and in causal order, the outside process's
  messages reach them too, the group's messages still reach the outside process, a
  latched message reaches a subscriber created after it; without the option (or where
  it is unavailable) the same group gives the same messages over DDS;
- a node calling a service of its own group is refused with one line, and so is a publish from a
  thread of a node's own (it ends the group); an error in a callback the group delivered to names
  that callback's node.
(The whole recognition group runs with it in test_end_to_end's composed replay, which must decide as
the separate processes do.)
"""
import json
import subprocess
import sys
import textwrap

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from gesture_hri.ros.graph import REPO, ros_env
from gesture_hri.ros.in_process import CWD_PROFILE, PROFILE_ENV, unavailable
from gesture_hri.ros.node_main import FAILED_LINE

N_OWN = 12  # messages the group's source publishes before the group stops (with >= 3 from outside heard)


def test_unavailable_names_what_stands_in_the_way(tmp_path):
    assert unavailable({}, cwd=tmp_path) is None
    assert unavailable({"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}, cwd=tmp_path) is None
    assert "rmw_cyclonedds_cpp" in unavailable({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, cwd=tmp_path)
    assert PROFILE_ENV in unavailable({PROFILE_ENV: "/etc/mine.xml"}, cwd=tmp_path)
    assert "FASTDDS_DEFAULT_PROFILES_FILE" in unavailable({"FASTDDS_DEFAULT_PROFILES_FILE": "x.xml"}, cwd=tmp_path)
    (tmp_path / CWD_PROFILE).write_text("<dds/>")
    assert CWD_PROFILE in unavailable({}, cwd=tmp_path)
    # once rclpy is initialised: the RMW in use (the group's own profile is then set)
    assert unavailable({PROFILE_ENV: "ours.xml"}, rmw="rmw_fastrtps_cpp") is None
    assert "rmw_cyclonedds_cpp" in unavailable({}, rmw="rmw_cyclonedds_cpp")


GROUP = textwrap.dedent("""
    import json, os, signal, sys
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from gesture_hri.ros.node_main import spin_nodes

    N_OWN, EXECUTOR = int(sys.argv[2]), sys.argv[3]
    RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    log = []

    class Source(Node):  # publishes a0, a1, ... on chat; 'ready' latched on state before anyone subscribes
        def __init__(self):
            super().__init__("source")
            self.create_publisher(String, "state", LATCHED).publish(String(data="ready"))
            self.pub = self.create_publisher(String, "chat", RELIABLE)
            self.k = 0
            self.create_timer(0.05, self.tick)

        def tick(self):
            if self.k < N_OWN and self.count_subscribers("chat") >= 3:  # the outside process is there too
                self.pub.publish(String(data=f"a{self.k}"))
                self.k += 1

    class Relay(Node):  # serialized in, r:<text> out
        def __init__(self):
            super().__init__("relay")
            from rclpy.serialization import deserialize_message
            self.decode = lambda data: deserialize_message(data, String).data
            self.pub = self.create_publisher(String, "relay", RELIABLE)
            self.create_subscription(String, "chat", self.on_chat, RELIABLE, raw=True)

        def on_chat(self, data):
            self.pub.publish(String(data="r:" + self.decode(data)))

    class Sink(Node):
        def __init__(self):
            super().__init__("sink")
            # a callback taking message info (rclpy's EventsExecutor cannot call one: with `single` only)
            on_chat = self.on_chat_with_info if EXECUTOR == "single" else self.on_chat
            self.create_subscription(String, "chat", on_chat, RELIABLE)
            self.create_subscription(String, "relay", lambda m: log.append(["relay", m.data]), RELIABLE)
            self.create_subscription(String, "state", lambda m: log.append(["state", m.data]), LATCHED)
            # a volatile subscriber gets no history (DDS keeps it for transient-local readers only)
            self.create_subscription(String, "state", lambda m: log.append(["volatile state", m.data]), RELIABLE)
            self.infos = []

        def on_chat_with_info(self, msg, info):
            if msg.data.startswith("a"):  # delivered in-process (or over DDS without the option)
                self.infos.append(sorted(info))
            self.on_chat(msg)

        def on_chat(self, msg):
            log.append(["chat", msg.data])
            own = sum(1 for t, d in log if t == "chat" and d.startswith("a"))
            heard = sum(1 for t, d in log if t == "chat" and d.startswith("e"))
            if own >= N_OWN and heard >= 3:
                print(json.dumps({"log": log, "info_keys": self.infos[0] if self.infos else None}), flush=True)
                os.kill(os.getpid(), signal.SIGINT)

    sys.exit(spin_nodes([Source, Relay, Sink], args=sys.argv[:1], executor=EXECUTOR, group="trio",
                        intra_process=sys.argv[1] == "on"))
""")


def run_group(probe, intra_process: str, executor: str = "events", extra_env=None):
    """Run GROUP with the probe outside it publishing e0, e1, ... on chat; (result, stderr, probe's chat and relay)."""
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    outside_chat = probe.collect(String, "/chat", reliable)
    outside_relay = probe.collect(String, "/relay", reliable)
    pub = probe.node.create_publisher(String, "/chat", reliable)
    env = ros_env(probe.context.get_domain_id()) | (extra_env or {})
    proc = subprocess.Popen([sys.executable, "-c", GROUP, intra_process, str(N_OWN), executor], env=env, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        k = 0
        while proc.poll() is None and k < 200:  # one message per wait, until the group has heard enough
            if pub.get_subscription_count() >= 2:
                pub.publish(String(data=f"e{k}"))
                k += 1
            probe.wait_for(lambda: proc.poll() is not None, 0.1)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-3000:]
    result = json.loads(out.splitlines()[-1])
    probe.wait_for(lambda: sum(1 for _, m in outside_relay if m.data.startswith("r:a")) >= N_OWN - 1
                   and sum(1 for _, m in outside_chat if m.data.startswith("a")) >= N_OWN - 1, 10)
    return result, err, [m.data for _, m in outside_chat], [m.data for _, m in outside_relay]


def check_delivery(result, outside_chat, outside_relay, causal_order: bool = True):
    log = result["log"]
    chat = [d for t, d in log if t == "chat"]
    relay = [d for t, d in log if t == "relay"]
    own = [d for d in chat if d.startswith("a")]
    assert own == [f"a{k}" for k in range(len(own))] and len(own) >= N_OWN  # each once, in order
    heard = [d for d in chat if d.startswith("e")]
    assert len(heard) >= 3 and heard == sorted(set(heard), key=lambda d: int(d[1:]))  # outside, each once
    for k in range(N_OWN - 1):  # (the last one's relay may come after the sink has stopped the group)
        assert ["relay", f"r:a{k}"] in log
        if causal_order:  # breadth-first: a message before what handling it caused
            assert log.index(["chat", f"a{k}"]) < log.index(["relay", f"r:a{k}"])
    assert len(relay) == len(set(relay))
    assert [d for t, d in log if t == "state"] == ["ready"]  # the latched message, once, to a later subscriber
    assert not [d for t, d in log if t == "volatile state"]
    # the outside process still gets the group's messages over DDS, each once and in order (the last one may be
    # on its way when the sink stops the group: the group's writer is gone before it is delivered)
    got = [d for d in outside_chat if d.startswith("a")]
    assert got == [f"a{k}" for k in range(len(got))] and len(got) >= N_OWN - 1
    assert {f"r:a{k}" for k in range(N_OWN - 1)} <= set(outside_relay)


@pytest.mark.ros
@pytest.mark.timeout(120)
@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_group_delivers_in_process_once_in_order_and_still_hears_and_feeds_other_processes(probe, executor):
    result, err, outside_chat, outside_relay = run_group(probe, "on", executor)
    check_delivery(result, outside_chat, outside_relay)
    if executor == "single":  # a callback taking message info gets rclpy's keys
        assert result["info_keys"] == ["publication_sequence_number", "received_timestamp",
                                       "reception_sequence_number", "source_timestamp"]
    delivered = [line for line in err.splitlines() if "messages delivered in-process" in line]
    assert delivered and int(delivered[-1].split(": ")[1].split()[0]) >= 2 * N_OWN, err[-2000:]
    assert "in-process delivery off" not in err


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_without_it_or_where_it_is_unavailable_the_group_talks_over_dds(probe, tmp_path):
    mine = tmp_path / "my_profile.xml"  # a profile of the user's: kept, and the option steps aside
    mine.write_text('<?xml version="1.0" encoding="UTF-8"?>\n'
                    '<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles/></dds>\n')
    result, err, outside_chat, outside_relay = run_group(probe, "on", extra_env={PROFILE_ENV: str(mine)})
    check_delivery(result, outside_chat, outside_relay, causal_order=False)  # (DDS: arrival order)
    assert f"run-group trio: in-process delivery off: {PROFILE_ENV} is set" in err
    assert "messages delivered in-process" not in err and mine.is_file()


def run_failing_group(script: str, domain_id: int):
    """Run a group script that must fail: its result (exit status 1 checked)."""
    result = subprocess.run([sys.executable, "-c", script], env=ros_env(domain_id), capture_output=True, text=True,
                            timeout=50, cwd=REPO)
    assert result.returncode == 1, result.stderr[-3000:]
    return result


SERVICE_GROUP = textwrap.dedent("""
    import sys
    from rclpy.node import Node
    from std_srvs.srv import Trigger
    from gesture_hri.ros.node_main import spin_nodes

    class Server(Node):
        def __init__(self):
            super().__init__("server")
            self.create_service(Trigger, "do_it", lambda request, response: response)

    class Caller(Node):
        def __init__(self):
            super().__init__("caller")
            self.create_client(Trigger, "do_it")

    sys.exit(spin_nodes([Server, Caller], args=sys.argv[:1], group="svc", intra_process=True))
""")


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_a_node_calling_a_service_of_its_own_group_is_refused_in_one_line(domain_id):
    result = run_failing_group(SERVICE_GROUP, domain_id)
    # (named by its module, as a node that fails in its constructor is: here __main__)
    assert "error: caller calls the service /do_it of server in the same in-process group" \
        in result.stderr, result.stderr[-3000:]
    assert "Traceback" not in result.stderr


FAILING_SUBSCRIBER = textwrap.dedent("""
    import sys
    from rclpy.node import Node
    from std_msgs.msg import String
    from gesture_hri.ros.node_main import spin_nodes

    class Talker(Node):
        def __init__(self):
            super().__init__("talker")
            self.pub = self.create_publisher(String, "chat", 10)
            self.create_timer(0.05, lambda: self.pub.publish(String(data="hello")))

    class Listener(Node):
        def __init__(self):
            super().__init__("listener")
            self.create_subscription(String, "chat", self.on_chat, 10)

        def on_chat(self, msg):
            raise RuntimeError("listener gave up")

    sys.exit(spin_nodes([Talker, Listener], args=sys.argv[:1], group="pair", intra_process=True))
""")


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_an_error_in_a_delivered_callback_names_the_subscriber_not_the_publisher(domain_id):
    result = run_failing_group(FAILING_SUBSCRIBER, domain_id)
    assert "RuntimeError: listener gave up" in result.stderr
    assert result.stderr.rstrip().endswith(FAILED_LINE.format(group="pair", node="listener")), result.stderr[-3000:]


THREADED_PUBLISHER = textwrap.dedent("""
    import sys, threading
    from rclpy.node import Node
    from std_msgs.msg import String
    from gesture_hri.ros.node_main import spin_nodes

    class Pacer(Node):  # publishes from a thread of its own, as the replay drivers do
        def __init__(self):
            super().__init__("pacer")
            self.pub = self.create_publisher(String, "chat", 10)
            self.create_timer(0.05, self.once)
            self.started = False

        def once(self):
            if not self.started:
                self.started = True
                threading.Thread(target=lambda: self.pub.publish(String(data="hello")), daemon=True).start()

    class Listener(Node):
        def __init__(self):
            super().__init__("listener")
            self.create_subscription(String, "chat", lambda msg: None, 10)

    sys.exit(spin_nodes([Pacer, Listener], args=sys.argv[:1], group="pair", intra_process=True))
""")


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_a_publish_from_a_thread_of_its_own_ends_the_group_in_one_line(domain_id):
    result = run_failing_group(THREADED_PUBLISHER, domain_id)
    assert "pacer: error: pacer published on /chat from a thread of its own" in result.stderr, result.stderr[-3000:]
    assert result.stderr.rstrip().endswith(FAILED_LINE.format(group="pair", node="pacer"))
    assert "Traceback" not in result.stderr
