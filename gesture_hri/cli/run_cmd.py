"""`gesture-hri run NODE [--executor K] [--ros-args ...]`: start one node by name (like `ros2 run gesture_hri NODE`)."""
import importlib
import sys

from gesture_hri.nodes import NODES


def add_executor_option(parser) -> None:
    from gesture_hri.ros.node_main import DEFAULT_EXECUTOR, EXECUTOR_ENV, EXECUTORS

    parser.add_argument("--executor", choices=EXECUTORS, default=None,
                        help=f"rclpy executor: events (EventsExecutor) or single (SingleThreadedExecutor); "
                             f"default ${EXECUTOR_ENV}, else {DEFAULT_EXECUTOR}")


def register(subparsers):
    parser = subparsers.add_parser("run", help="run one node of the graph by name")
    add_executor_option(parser)
    parser.add_argument("node", choices=sorted(NODES), help="node to run")
    parser.set_defaults(func=run, accepts_extra=True)


def node_class(name: str):
    """The Node subclass of node ``name`` (the class behind its console-script entry point)."""
    module_name, func_name = NODES[name].split(":")
    return getattr(importlib.import_module(module_name), func_name).node_class


def run(args) -> int:
    from gesture_hri.ros.node_main import spin_node

    return spin_node(node_class(args.node), args=[sys.argv[0], *args.extra], executor=args.executor)
