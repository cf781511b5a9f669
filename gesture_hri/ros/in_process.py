"""In-process delivery between the nodes of a group (rclcpp's intra-process communication, for rclpy).

In a group run with it (``gesture-hri run-group --intra-process``; params/pipeline.yaml
``intra_process: true``), a message that a node of the group publishes is handed to
every subscription of the group's other nodes on that topic directly, in the same
thread, right after the publish: no DDS round trip and no executor wake-up per hop.
It is still published to DDS for every other process. The process's DDS participant
ignores its own endpoints (Fast DDS's ``fastdds.ignore_local_endpoints``), so a
subscription of the group never also gets the DDS copy of a message of the group,
while it still gets every other process's messages on the topic.

- Order: breadth-first, as an executor would take them: the messages published while
  one is being handled are handled after it, in the order they were published (a
  fused frame reaches every subscriber of /hand/frame before the segment event it
  caused does).
- What a callback gets is what DDS would give it: the serialized bytes for a ``raw``
  subscription, a fresh copy of the message otherwise; a callback taking message info
  gets one with the publish time as source and reception stamp.
- A pair is routed only when DDS would match it (same type, compatible QoS); a
  transient-local publisher's last ``depth`` messages reach a subscription created
  later, as DDS durability would deliver them.
- Services are not routed: a client of a service served by the same group could never
  reach it, so creating such a pair is an error naming both.
- Fast DDS only (``rmw_fastrtps_cpp``, ROS 2's default here), and only when no Fast DDS
  profile file of the user's is in effect (the property comes with this process's
  profile, which would replace it): otherwise the group runs over DDS as without the
  option and :func:`unavailable` says why.
"""
from __future__ import annotations

import inspect
import os
import tempfile
import time
from collections import deque
from pathlib import Path

from rclpy.qos import DurabilityPolicy, QoSCompatibility, qos_check_compatible
from rclpy.serialization import deserialize_message, serialize_message

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
USER_PROFILE_ENVS = (PROFILE_ENV, "FASTDDS_DEFAULT_PROFILES_FILE")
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
    """A group's nodes need something in-process delivery cannot give (a service of the same group):
    reported as one line, like a bad parameter."""


def unavailable(environ=os.environ, cwd: Path | None = None) -> str | None:
    """Why in-process delivery cannot be used in this environment, or None if it can."""
    rmw = environ.get("RMW_IMPLEMENTATION") or FAST_DDS_RMWS[0]
    if rmw not in FAST_DDS_RMWS:
        return f"RMW_IMPLEMENTATION={rmw} (needs Fast DDS, rmw_fastrtps_cpp)"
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
        environ[PROFILE_ENV] = str(path)

    def close(self) -> None:
        """After rclpy's shutdown: the file and the variable go (they were this object's)."""
        self.environ.pop(PROFILE_ENV, None)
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
        self.history = deque(maxlen=max(1, qos.depth)) \
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else None


class InProcessRouter:
    """Delivers the group's publications to the group's subscriptions (see the module docstring).

    `routed` makes the node classes register their endpoints here; `stop` ends the routing
    (publishes then go to DDS only, as when the executor has stopped taking messages)."""

    def __init__(self):
        self._routes: dict[int, _Route] = {}            # id(publisher) -> its route
        self._subscriptions: dict[str, list] = {}       # topic -> [(node, subscription)]
        self._with_info: dict[int, bool] = {}           # id(subscription) -> its callback takes message info
        self._targets: dict[int, list] = {}             # id(publisher) -> subscriptions it reaches (cache)
        self._clients: dict[str, list] = {}             # service name -> [node]
        self._services: dict[str, object] = {}          # service name -> node serving it
        self._queue: deque = deque()
        self._draining = False
        self._spinning = False
        self.stopped = False
        self.delivered = 0

    def routed(self, node_class):
        """A subclass of ``node_class`` whose endpoints this router sees (its name, module and docs kept)."""
        router = self
        return type(node_class.__name__, (_RoutedEndpoints, node_class),
                    {"_router": router, "__module__": node_class.__module__, "__doc__": node_class.__doc__})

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
        self._subscriptions.setdefault(subscription.topic_name, []).append((node, subscription))
        self._with_info[id(subscription)] = takes_message_info(subscription.callback)
        self._targets.clear()
        history = [(subscription, payload) for route in self._routes.values()
                   if route.history and self._matches(route, node, subscription) for payload in route.history]
        if history:  # a late-joining transient-local reader gets the history, from the executor (as DDS would)
            self._queue.extend(history)
            if self._spinning:
                self._drain_soon(node)

    def remove_subscription(self, subscription) -> None:
        for pairs in self._subscriptions.values():
            pairs[:] = [(n, s) for n, s in pairs if s is not subscription]
        self._queue = deque(item for item in self._queue if item[0] is not subscription)
        self._targets.clear()

    def add_client(self, node, name: str) -> None:
        server = self._services.get(name)
        if server is not None and server is not node:
            raise InProcessError(f"{node.get_name()} calls the service {name} of {server.get_name()} in the same "
                                 f"in-process group: services are not delivered in-process (run this group "
                                 f"without intra_process)")
        self._clients.setdefault(name, []).append(node)

    def add_service(self, node, name: str) -> None:
        callers = [n for n in self._clients.get(name, []) if n is not node]
        if callers:
            raise InProcessError(f"{callers[0].get_name()} calls the service {name} of {node.get_name()} in the "
                                 f"same in-process group: services are not delivered in-process (run this group "
                                 f"without intra_process)")
        self._services[name] = node

    # -- delivery ----------------------------------------------------------------------------------------------

    @staticmethod
    def _matches(route: _Route, node, subscription) -> bool:
        publisher = route.publisher
        if node is route.node or subscription.msg_type is not publisher.msg_type:
            return False  # (a node hearing itself: DDS ignores it too with local endpoints ignored)
        compatibility, _ = qos_check_compatible(publisher.qos_profile, subscription.qos_profile)
        return compatibility != QoSCompatibility.ERROR

    def _targets_of(self, route: _Route) -> list:
        targets = self._targets.get(id(route.publisher))
        if targets is None:
            targets = [s for n, s in self._subscriptions.get(route.publisher.topic_name, ())
                       if self._matches(route, n, s)]
            self._targets[id(route.publisher)] = targets
        return targets

    def _publish(self, route: _Route, dds_publish, msg) -> None:
        targets = [] if self.stopped else self._targets_of(route)
        if not targets and route.history is None:
            dds_publish(msg)
            return
        data = msg if isinstance(msg, (bytes, bytearray)) else serialize_message(msg)
        dds_publish(data)  # every other process gets it as before (serialized once for both)
        route.sequence += 1
        payload = (bytes(data), route.publisher.msg_type, time.time_ns(), route.sequence)
        if route.history is not None:
            route.history.append(payload)
        self._queue.extend((subscription, payload) for subscription in targets)
        self._drain()

    def _drain(self) -> None:
        if self._draining:  # a callback published: its messages wait their turn in the queue
            return
        self._draining = True
        try:
            while self._queue and not self.stopped:
                subscription, (data, msg_type, stamp_ns, sequence) = self._queue.popleft()
                msg = data if subscription.raw else deserialize_message(data, msg_type)
                self.delivered += 1
                if self._with_info.get(id(subscription)):
                    subscription.callback(msg, _message_info(stamp_ns, sequence))
                else:
                    subscription.callback(msg)
        finally:
            self._draining = False

    def _drain_soon(self, node) -> None:
        """Drain from the executor: a one-shot timer of ``node`` (EventsExecutor has no guard conditions)."""
        def once():
            node.destroy_timer(timer)
            self._drain()

        timer = node.create_timer(0.0, once)

    def start(self) -> None:
        """Before spinning (every node constructed): deliver what construction queued (transient-local
        history); later such deliveries come from the executor."""
        self._spinning = True
        self._drain()

    def stop(self) -> None:
        """No more in-process delivery; what is queued is dropped (the group is shutting down)."""
        self.stopped = True
        self._queue.clear()


class _RoutedEndpoints:
    """Mixin in front of a Node subclass: its publishers, subscriptions, clients and services are told to
    ``_router`` (an :class:`InProcessRouter`) as they are created and destroyed."""

    _router: InProcessRouter

    def create_publisher(self, *args, **kwargs):
        publisher = super().create_publisher(*args, **kwargs)
        self._router.add_publisher(self, publisher)
        return publisher

    def create_subscription(self, *args, **kwargs):
        subscription = super().create_subscription(*args, **kwargs)
        self._router.add_subscription(self, subscription)
        return subscription

    def create_client(self, *args, **kwargs):
        client = super().create_client(*args, **kwargs)
        self._router.add_client(self, self.resolve_service_name(client.srv_name))
        return client

    def create_service(self, *args, **kwargs):
        service = super().create_service(*args, **kwargs)
        self._router.add_service(self, self.resolve_service_name(service.srv_name))
        return service

    def destroy_publisher(self, publisher) -> bool:
        self._router.remove_publisher(publisher)
        return super().destroy_publisher(publisher)

    def destroy_subscription(self, subscription) -> bool:
        self._router.remove_subscription(subscription)
        return super().destroy_subscription(subscription)
