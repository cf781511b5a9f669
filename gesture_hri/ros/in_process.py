"""In-process delivery between the nodes of a group (rclcpp's intra-process communication, for rclpy).

In a group run with it (``gesture-hri run-group --intra-process``; params/pipeline.yaml
``intra_process: true``), a message that a node of the group publishes is handed to
every subscription of the group's nodes on that topic directly, in the same thread,
once the publishing callback returns: no DDS round trip and no executor wake-up per hop.
It is still published to DDS for every other process. The process's DDS participant
ignores its own endpoints (Fast DDS's ``fastdds.ignore_local_endpoints``), so a
subscription of the group never also gets the DDS copy of a message of the group,
while it still gets every other process's messages on the topic.

- Order: breadth-first, as an executor would take them: what a callback of the group
  (subscription, timer, service) publishes is delivered once it returns, in publish
  order, and so on (a fused frame reaches every subscriber of /hand/frame before the
  segment event it caused does; every frame fusion releases at once reaches DDS first).
  Nothing is delivered before the group spins (no callback of a node under construction).
- What a callback gets is what DDS would give it: the serialized bytes for a ``raw``
  subscription, a fresh copy of the message otherwise; a callback taking message info
  gets one with the publish time as source and reception stamp.
- A pair is routed only when DDS would match it (same type, compatible QoS; a node's own
  subscription to its own topic included); a transient-local publisher's last messages
  reach a transient-local subscription created later (at most its depth), as DDS
  durability would deliver them.
- Services are not routed: a client of a service served by the same group could never
  reach it, so creating such a pair is an error naming both. Nor are actions (rclpy
  creates their endpoints in C): not for a group whose nodes talk by actions.
- ``Publisher.get_subscription_count`` / ``Subscription.get_publisher_count`` count DDS
  matches, i.e. other processes only (``Node.count_subscribers`` still counts the group).
- One thread: the group's nodes must publish from the thread that spins them (a node
  publishing from a thread of its own, like the replay drivers, ends the group when it does).
  Held are subscription, timer and service callbacks; a publish from any other context
  (a future's done-callback, a QoS event, an ``async`` callback) is delivered at once.
- Fast DDS only (``rmw_fastrtps_cpp``, ROS 2's default here), and only when no Fast DDS
  profile file of the user's is in effect (the property comes with this process's
  profile, which would replace it): otherwise the group runs over DDS as without the
  option and :func:`unavailable` says why.
"""
from __future__ import annotations

import functools
import inspect
import os
import signal
import tempfile
import threading
import time
from collections import deque
from pathlib import Path

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSCompatibility, qos_check_compatible
from rclpy.serialization import deserialize_message, serialize_message

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # Fast DDS 2 (Jazzy); 3 reads the other one: both are set
USER_PROFILE_ENVS = (PROFILE_ENV, "FASTDDS_DEFAULT_PROFILES_FILE")
MAX_HISTORY = 5000  # a KEEP_ALL transient-local publisher's history (Fast DDS's default max_samples)
CWD_PROFILE = "DEFAULT_FASTRTPS_PROFILES.xml"  # Fast DDS loads it from the working directory when no file is set
FAST_DDS_RMWS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")
PROFILE_XML = """<?xml version="1.0" encoding="UTF-8"?>
<!-- written by gesture_hri (gesture_hri/ros/in_process.py) for one group process -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="gesture_hri_in_process" is_default_profile="true">
      <rtps>
        <propertiesPolicy>
          <properties>
            <property><name>fastdds.ignore_local_endpoints</name><value>true</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


class InProcessError(ValueError):
    """A group's nodes need something in-process delivery cannot give (a service of the same group, a
    publish from a thread of a node's own): reported as one line, like a bad parameter."""


def unavailable(environ=os.environ, cwd: Path | None = None, rmw: str | None = None) -> str | None:
    """Why in-process delivery cannot be used in this environment, or None if it can; with ``rmw`` (the RMW
    in use, once rclpy is initialised: Fast DDS is only assumed where RMW_IMPLEMENTATION is unset) why not
    with that one."""
    if rmw is not None:
        return None if rmw in FAST_DDS_RMWS else f"the RMW is {rmw} (needs Fast DDS, rmw_fastrtps_cpp)"
    chosen = environ.get("RMW_IMPLEMENTATION") or FAST_DDS_RMWS[0]
    if chosen not in FAST_DDS_RMWS:
        return f"RMW_IMPLEMENTATION={chosen} (needs Fast DDS, rmw_fastrtps_cpp)"
    for name in USER_PROFILE_ENVS:
        if environ.get(name):
            return f"{name} is set (a Fast DDS profile of yours; this option would replace it)"
    if ((cwd or Path.cwd()) / CWD_PROFILE).is_file():
        return f"{CWD_PROFILE} in the working directory (a Fast DDS profile of yours; this option would replace it)"
    return None


class IgnoreLocalEndpoints:
    """The Fast DDS profile that keeps this process's participant from matching its own readers and writers:
    written to a private temporary file and named in the environment before ``rclpy.init``; removed by `close`."""

    def __init__(self, environ=os.environ):
        self.environ = environ
        self._dir = tempfile.TemporaryDirectory(prefix="gesture_hri_dds_")
        path = Path(self._dir.name) / "in_process_profile.xml"
        path.write_text(PROFILE_XML)
        for name in USER_PROFILE_ENVS:
            environ[name] = str(path)

    def close(self) -> None:
        """Once the participant exists (or the process ends): the file and the variables go (they were this
        object's); a second call does nothing."""
        for name in USER_PROFILE_ENVS:
            self.environ.pop(name, None)
        self._dir.cleanup()


def takes_message_info(callback) -> bool:
    """Whether a subscription callback takes ``(msg, info)`` (rclpy's rule: one argument, else two)."""
    try:
        inspect.signature(callback).bind(object())
        return False
    except TypeError:
        return True


def _message_info(now_ns: int, sequence: int) -> dict:
    return {"source_timestamp": now_ns, "received_timestamp": now_ns,
            "publication_sequence_number": sequence, "reception_sequence_number": sequence}


class _Route:
    """One publisher's side: its node, its messages' sequence number and, when transient local, its history."""

    def __init__(self, node, publisher):
        self.node, self.publisher, self.sequence = node, publisher, 0
        qos = publisher.qos_profile
        self.history = None
        if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
            self.history = deque(maxlen=MAX_HISTORY if qos.history == HistoryPolicy.KEEP_ALL else max(1, qos.depth))


class InProcessRouter:
    """Delivers the group's publications to the group's subscriptions (see the module docstring).

    `routed` makes the node classes register their endpoints and callbacks here; `start`
    (once every node is constructed) begins the deliveries, `stop` ends them (publishes then
    go to DDS only, as when the executor has stopped taking messages). Single-threaded: a
    publish from another thread than the one that spins the group is an error."""

    def __init__(self):
        self._routes: dict[int, _Route] = {}            # id(publisher) -> its route
        self._subscriptions: dict[str, list] = {}       # topic -> [(node, subscription, takes message info)]
        self._targets: dict[int, list] = {}             # id(publisher) -> [(node, subscription, info)] (cache)
        self._clients: dict[str, list] = {}             # service name -> [node]
        self._services: dict[str, object] = {}          # service name -> node serving it
        self._queue: deque = deque()                    # (node, subscription, takes info, payload)
        self._busy = False  # inside a callback or a delivery: what is published waits in the queue
        self._spinning = False
        self._thread = threading.get_ident()
        self.stopped = False
        self.delivered = 0
        self.failure: InProcessError | None = None  # a publish from another thread: the group ends with it

    def routed(self, node_class):
        """A subclass of ``node_class`` whose endpoints this router sees (its name, module and docs kept)."""
        return type(node_class.__name__, (_RoutedEndpoints, node_class),
                    {"_router": self, "__module__": node_class.__module__, "__doc__": node_class.__doc__})

    def held(self, callback):
        """``callback`` (of a subscription, timer or service of the group) such that what it publishes reaches
        the group after it returns, breadth-first, as an executor would take it."""
        if inspect.iscoroutinefunction(callback):
            return callback  # (an executor awaits it: it cannot be held; none here)

        # functools.wraps: rclpy (and the executors) see the callback's own signature ((msg) or (msg, info), a
        # timer's arguments), inspect.signature following __wrapped__
        @functools.wraps(callback)
        def run(*args, **kwargs):
            if self._busy:  # (a delivery: the drain is already running)
                return callback(*args, **kwargs)
            self._busy = True
            try:
                result = callback(*args, **kwargs)
            finally:
                self._busy = False
            self._drain()
            return result

        return run

    # -- endpoints (called by _RoutedEndpoints) ---------------------------------------------------------------

    def add_publisher(self, node, publisher) -> None:
        self._routes[id(publisher)] = route = _Route(node, publisher)
        original = publisher.publish
        publisher.publish = lambda msg: self._publish(route, original, msg)
        self._targets.clear()

    def remove_publisher(self, publisher) -> None:
        self._routes.pop(id(publisher), None)
        self._targets.clear()

    def add_subscription(self, node, subscription) -> None:
        entry = (node, subscription, takes_message_info(subscription.callback))
        self._subscriptions.setdefault(subscription.topic_name, []).append(entry)
        self._targets.clear()
        qos = subscription.qos_profile
        if qos.durability != DurabilityPolicy.TRANSIENT_LOCAL:
            return  # a late-joining transient-local reader gets the history (at most its depth), as from DDS
        for route in self._routes.values():
            if route.history and self._matches(route, subscription):
                history = list(route.history)
                self._queue.extend((*entry, payload) for payload in
                                   (history if qos.history == HistoryPolicy.KEEP_ALL else history[-max(1, qos.depth):]))

    def remove_subscription(self, subscription) -> None:
        for entries in self._subscriptions.values():
            entries[:] = [e for e in entries if e[1] is not subscription]
        self._queue = deque(item for item in self._queue if item[1] is not subscription)
        self._targets.clear()

    def add_client(self, node, name: str) -> None:
        server = self._services.get(name)
        if server is not None:
            raise InProcessError(_service_refusal(node, name, server))
        self._clients.setdefault(name, []).append(node)

    def add_service(self, node, name: str) -> None:
        callers = self._clients.get(name)
        if callers:
            raise InProcessError(_service_refusal(callers[0], name, node))
        self._services[name] = node

    def remove_client(self, node, name: str) -> None:
        callers = self._clients.get(name, [])
        if node in callers:
            callers.remove(node)

    def remove_service(self, node, name: str) -> None:
        if self._services.get(name) is node:
            del self._services[name]

    # -- delivery ----------------------------------------------------------------------------------------------

    @staticmethod
    def _matches(route: _Route, subscription) -> bool:
        """As DDS would match them: the same type and compatible QoS (a node hears its own topic too)."""
        publisher = route.publisher
        if subscription.msg_type is not publisher.msg_type:
            return False
        compatibility, _ = qos_check_compatible(publisher.qos_profile, subscription.qos_profile)
        return compatibility != QoSCompatibility.ERROR

    def _targets_of(self, route: _Route) -> list:
        targets = self._targets.get(id(route.publisher))
        if targets is None:
            targets = [e for e in self._subscriptions.get(route.publisher.topic_name, ())
                       if self._matches(route, e[1])]
            self._targets[id(route.publisher)] = targets
        return targets

    def _publish(self, route: _Route, dds_publish, msg) -> None:
        if threading.get_ident() != self._thread:  # dropped; the group ends with the error (`spin_nodes`)
            if self.failure is None:
                self.failure = InProcessError(f"{route.node.get_name()} published on {route.publisher.topic_name} "
                                              f"from a thread of its own: an in-process group delivers from the "
                                              f"thread that spins it only (run this node without intra_process)")
                self.failure.node = route.node
                self.stopped = True
                os.kill(os.getpid(), signal.SIGINT)
            return
        targets = [] if self.stopped else self._targets_of(route)
        if not targets and route.history is None:
            dds_publish(msg)
            return
        if not isinstance(msg, (bytes, route.publisher.msg_type)):  # as rclpy's publish would refuse it
            raise TypeError(f"Expected {route.publisher.msg_type}, got {type(msg)}")
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        dds_publish(data)  # every other process gets it as before (serialized once for both)
        route.sequence += 1
        payload = (data, route.publisher.msg_type, time.time_ns(), route.sequence)
        if route.history is not None:
            route.history.append(payload)
        self._queue.extend((*entry, payload) for entry in targets)
        self._drain()

    def _drain(self) -> None:
        """Deliver what is queued, in order, unless a callback or a delivery is running (it drains after)."""
        if self._busy or not self._spinning:
            return
        self._busy = True
        try:
            while self._queue and not self.stopped:
                node, subscription, with_info, (data, msg_type, stamp_ns, sequence) = self._queue.popleft()
                msg = data if subscription.raw else deserialize_message(data, msg_type)
                self.delivered += 1
                args = (msg, _message_info(stamp_ns, sequence)) if with_info else (msg,)
                try:
                    node._deliver_in_process(subscription.callback, args)
                except Exception as exc:  # (it leaves through the publisher's callback: say where it was)
                    exc.add_note(f"in-process delivery to {node.get_name()} on {subscription.topic_name}")
                    raise
        finally:
            self._busy = False

    def start(self) -> None:
        """Before spinning (every node constructed): deliver what construction queued (transient-local
        history); from now on deliveries follow each publish."""
        self._spinning = True
        self._drain()

    def stop(self) -> None:
        """No more in-process delivery; what is queued is dropped (the group is shutting down)."""
        self.stopped = True
        self._queue.clear()


def _service_refusal(caller, name: str, server) -> str:
    return (f"{caller.get_name()} calls the service {name} of {server.get_name()} in the same in-process group: "
            f"services are not delivered in-process (run this group without intra_process)")


class _RoutedEndpoints:
    """Mixin in front of a Node subclass: its publishers, subscriptions, clients and services are told to
    ``_router`` (an :class:`InProcessRouter`) as they are created and destroyed, and its callbacks are held
    (`InProcessRouter.held`)."""

    _router: InProcessRouter

    def _deliver_in_process(self, callback, args):
        """Call a subscription callback of this node for the router (an error in it names this node)."""
        return callback(*args)

    def create_publisher(self, *args, **kwargs):
        publisher = super().create_publisher(*args, **kwargs)
        self._router.add_publisher(self, publisher)
        return publisher

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        subscription = super().create_subscription(msg_type, topic, self._router.held(callback), *args, **kwargs)
        self._router.add_subscription(self, subscription)
        return subscription

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        return super().create_timer(timer_period_sec, self._router.held(callback), *args, **kwargs)

    def create_client(self, *args, **kwargs):
        client = super().create_client(*args, **kwargs)
        self._router.add_client(self, self.resolve_service_name(client.srv_name))
        return client

    def create_service(self, srv_type, srv_name, callback, *args, **kwargs):
        service = super().create_service(srv_type, srv_name, self._router.held(callback), *args, **kwargs)
        self._router.add_service(self, self.resolve_service_name(service.srv_name))
        return service

    def destroy_publisher(self, publisher) -> bool:
        self._router.remove_publisher(publisher)
        return super().destroy_publisher(publisher)

    def destroy_subscription(self, subscription) -> bool:
        self._router.remove_subscription(subscription)
        return super().destroy_subscription(subscription)

    def destroy_client(self, client) -> bool:
        self._router.remove_client(self, self.resolve_service_name(client.srv_name))
        return super().destroy_client(client)

    def destroy_service(self, service) -> bool:
        self._router.remove_service(self, self.resolve_service_name(service.srv_name))
        return super().destroy_service(service)
