"""`gesture-hri run NODE [--ros-args ...]`: start one node by name (like `ros2 run gesture_hri NODE`)."""
import importlib
import sys

from gesture_hri.nodes import NODES


def register(subparsers):
    parser = subparsers.add_parser("run", help="run one node of the graph by name")
    parser.add_argument("node", choices=sorted(NODES), help="node to run")
    parser.set_defaults(func=run, accepts_extra=True)


def run(args) -> int:
    module_name, func_name = NODES[args.node].split(":")
    main = getattr(importlib.import_module(module_name), func_name)
    try:
        return main([sys.argv[0], *args.extra]) or 0
    except SystemExit as exc:
        return int(exc.code or 0)
