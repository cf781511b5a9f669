"""A short-lived node for the command-line tools (topic, bag), on loopback by default."""
import contextlib
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from gesture_hri.ros.node_main import loopback_default


@contextlib.contextmanager
def tool_node(name: str):
    """Init rclpy, yield a node, and shut down cleanly (also on Ctrl-C)."""
    loopback_default()
    rclpy.init()
    node = rclpy.create_node(name, start_parameter_services=False)
    try:
        yield node
    except ExternalShutdownException:  # TERM / Ctrl-C while spinning (rclpy's handlers): the command stops there
        raise KeyboardInterrupt from None
    except Exception:
        # TERM / Ctrl-C between two rclpy calls: rclpy's handler shut the context down, and the next call on the
        # node fails ("context is invalid"); that is the same interruption, not an error of the command
        if not node.context.ok():
            raise KeyboardInterrupt from None
        raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def wait_for_topics(node, topics, timeout: float) -> dict[str, str]:
    """Wait until every topic in ``topics`` has a publisher (or ``timeout``); return {topic: type} found."""
    deadline = time.monotonic() + timeout
    found = {}
    while True:
        graph = dict(node.get_topic_names_and_types())
        found = {t: graph[t][0] for t in topics if t in graph and node.count_publishers(t) > 0}
        if len(found) == len(topics) or time.monotonic() >= deadline:
            return found
        rclpy.spin_once(node, timeout_sec=0.1)
