"""The ``main()`` shared by every node: init, spin, clean shutdown on Ctrl-C / TERM.

A bad configuration (models directory, parameter file or value) ends the node with
one line ``<node>: error: <cause>`` and exit status 1 (:mod:`gesture_hri.errors`;
the traceback only with GESTURE_HRI_DEBUG=1).
"""
import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from gesture_hri.errors import report_user_error, user_errors
from gesture_hri.ros.parent_watch import start_parent_watch


def loopback_default() -> None:
    """Keep DDS discovery on this machine unless the user chose otherwise."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt


def spin_node(node_class, args=None) -> int:
    """Create ``node_class()``, spin it until shutdown and clean up; return an exit code."""
    loopback_default()
    # Ctrl-C and TERM (as run_pipeline.sh sends) both raise KeyboardInterrupt in the
    # spinning thread, so the node's close() still runs with a valid context.
    node = None
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)  # fails on bad --ros-args
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
        start_parent_watch(log=lambda text: print(text, file=sys.stderr, flush=True))  # SIGINT if the launcher dies
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # Short waits, so that a signal is seen within 0.1 s even by a node with no timer.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except user_errors() as exc:
        return report_user_error(node_name(node_class, node), exc)
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def node_name(node_class, node=None) -> str:
    """The node's name; before it has one (its constructor failed), its module's (= its default name)."""
    return node.get_name() if node is not None else node_class.__module__.rpartition(".")[2]


def node_entry(node_class):
    """Build a console-script ``main`` for ``node_class``."""

    def main(args=None):
        sys.exit(spin_node(node_class, args=args))

    main.__doc__ = f"Run the {node_class.__name__} node."
    return main
