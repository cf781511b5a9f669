"""`gesture-hri run-group NODE... [--ros-args ...]`: several nodes in one process on one executor.

ROS 2's composition without components: the nodes share one process, one rclpy
context and one executor: fewer processes to wake, no interpreter per node. Messages
between them go through DDS, or with ``--intra-process`` are handed over in the
process (rclcpp's intra-process communication, which rclpy lacks:
:mod:`gesture_hri.ros.in_process`) while other processes still get them over DDS.
Each node keeps its name, its parameters and its topics; ``--ros-args`` apply to all
of them (``-p NODE:NAME:=VALUE`` to one). A node that fails ends the group, naming it
(``run-group GROUP: node 'NAME' failed``). Groups of the pipeline:
params/pipeline.yaml, ``groups``.
"""
import sys

from gesture_hri.nodes import NODES


def register(subparsers):
    from gesture_hri.cli.run_cmd import add_executor_option

    parser = subparsers.add_parser("run-group", help="run several nodes of the graph in one process")
    add_executor_option(parser)
    parser.add_argument("--name", default=None, help="the group's name in messages (default: the nodes' names)")
    parser.add_argument("--intra-process", action="store_true",
                        help="deliver the messages between the group's nodes in-process (Fast DDS; not for a "
                             "group whose nodes call each other's services)")
    parser.add_argument("nodes", nargs="+", choices=sorted(NODES), metavar="NODE",
                        help=f"nodes to run, constructed in this order (one of {', '.join(sorted(NODES))})")
    parser.set_defaults(func=run, accepts_extra=True)


def run(args) -> int:
    from gesture_hri.cli.run_cmd import node_class
    from gesture_hri.ros.node_main import spin_nodes

    if len(set(args.nodes)) != len(args.nodes):
        print("gesture-hri run-group: error: a node is named twice", file=sys.stderr)
        return 2
    return spin_nodes([node_class(name) for name in args.nodes], args=[sys.argv[0], *args.extra],
                      executor=args.executor, group=args.name or "+".join(args.nodes),
                      intra_process=args.intra_process)
