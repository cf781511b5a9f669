"""The ``main()`` shared by every node: init, spin, clean shutdown on Ctrl-C / TERM.

One process runs one node (``gesture-hri run NODE``) or a group of nodes on one
executor (``gesture-hri run-group NODE...``, ROS 2's composition without
components). The executor is ``events`` (rclpy.experimental.EventsExecutor, the
default: about a quarter of the CPU of the other) or ``single``
(SingleThreadedExecutor), chosen by ``--executor`` or ``GESTURE_HRI_EXECUTOR``.

A bad configuration (models directory, parameter file or value) ends the process
with one line ``<node>: error: <cause>`` and exit status 1 (:mod:`gesture_hri.errors`;
the traceback only with GESTURE_HRI_DEBUG=1); any other exception of a node ends it
with its traceback. In a group the failing node is named on a last line
``run-group GROUP: node 'NAME' failed`` and every other node of the group is closed.
With ``intra_process`` the group's nodes hand each other their messages in-process
(:mod:`gesture_hri.ros.in_process`) and DDS carries only what crosses the process.

A node ends its process itself (its replay or task is done: ``exit_when_done``) by
setting its ``exit_requested`` event, from a callback or a thread of its own: the
main thread sees it within 0.1 s and stops as on Ctrl-C. The context is never shut
down from a node's thread, which can race the executor's own use of it. ``kill -USR1
PID`` prints every thread's Python stack to the node's stderr (a node that hangs).
"""
import gc
import os
import signal
import sys
import threading
import traceback

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from gesture_hri.errors import report_user_error, user_errors
from gesture_hri.ros.params import check_overrides
from gesture_hri.ros.parent_watch import start_parent_watch

EXECUTORS = ("events", "single")
EXECUTOR_ENV = "GESTURE_HRI_EXECUTOR"
DEFAULT_EXECUTOR = "events"
FAILED_LINE = "run-group {group}: node '{node}' failed"


def loopback_default() -> None:
    """Keep DDS discovery on this machine unless the user chose otherwise."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def executor_kind(kind: str | None = None) -> str:
    """``kind``, else ``$GESTURE_HRI_EXECUTOR``, else the default; a ValueError names the choices."""
    kind = kind or os.environ.get(EXECUTOR_ENV) or DEFAULT_EXECUTOR
    if kind not in EXECUTORS:
        raise ValueError(f"executor {kind!r}: expected one of {', '.join(EXECUTORS)} "
                         f"(--executor or {EXECUTOR_ENV})")
    return kind


def make_executor(kind: str):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def freeze_start_up_objects() -> None:
    """Move every object alive now (modules, models, the nodes) out of the cyclic collector's sight.

    A full collection scans every tracked object: with torch, sklearn and the models loaded,
    about 250 000 of them and 60-150 ms on this VM, a pause in the middle of a decision or a
    control period whenever one runs. Frozen (``gc.freeze``), they are never scanned again;
    they were meant to live as long as the process anyway.
    """
    gc.collect()
    gc.freeze()


STACK_DUMP = "(most recent call first)"  # in the header of each thread's stack that `print_stacks` prints


def print_stacks(signum=None, frame=None, file=None) -> None:
    """Print every thread's Python stack, most recent call first, to ``file`` (stderr); a signal handler."""
    file = file or sys.stderr
    names = {thread.ident: thread.name for thread in threading.enumerate()}
    lines = []
    for ident, top in sys._current_frames().items():
        lines.append(f"Thread {names.get(ident, ident)} {STACK_DUMP}:")
        lines += [f'  File "{f.filename}", line {f.lineno} in {f.name}' for f in reversed(traceback.extract_stack(top))]
    print("\n".join(lines), file=file, flush=True)


def stacks_on_usr1() -> None:
    """``kill -USR1 PID`` prints every thread's stack to stderr (where a process seems to hang, start-up too).

    A Python handler, so the dump waits for the main thread to come back to the interpreter (the spin loop
    does every 0.1 s; a main thread stuck in a C call prints nothing): faulthandler's dump, which does not
    wait, read the frames of a thread that was ending and crashed the process (a CI run of 2026-12-25)."""
    try:
        signal.signal(signal.SIGUSR1, print_stacks)
    except (AttributeError, ValueError):  # no SIGUSR1 here, or not the main thread
        pass


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt


def exit_requests(nodes) -> list:
    """The ``exit_requested`` events of those of ``nodes`` that have one (a node sets it to end the process)."""
    return [node.exit_requested for node in nodes if getattr(node, "exit_requested", None) is not None]


def failing_node(exc: BaseException, nodes) -> object | None:
    """The node among ``nodes`` whose method raised ``exc`` (the innermost in its traceback), if any."""
    found, tb = None, exc.__traceback__
    while tb is not None:
        owner = tb.tb_frame.f_locals.get("self")
        if any(owner is node for node in nodes):
            found = owner
        tb = tb.tb_next
    return found


def in_process_off(label: str, why: str) -> None:
    print(f"{label}: in-process delivery off: {why}; the nodes talk over DDS", file=sys.stderr, flush=True)


def spin_nodes(node_classes, args=None, executor: str | None = None, group: str | None = None,
               intra_process: bool = False) -> int:
    """Create each of ``node_classes`` in one process, spin them on one executor until shutdown,
    close them; return an exit code (see the module docstring)."""
    loopback_default()
    stacks_on_usr1()
    # (named in errors before a node exists: a lone node by its default name, a group by the group)
    nodes, constructing = [], node_classes[0] if group is None else None
    stop = {"flag": False}
    spinner, failed, rc = None, None, 0
    label = f"run-group {group}" if group is not None else node_name(node_classes[0])
    router = profile = None
    try:
        kind = executor_kind(executor)
        if intra_process:  # the profile must be in place before the process's participant exists
            from gesture_hri.ros import in_process

            why = in_process.unavailable()
            if why is None:
                profile = in_process.IgnoreLocalEndpoints()
            else:
                in_process_off(label, why)
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)  # fails on bad --ros-args
        if profile is not None:  # Fast DDS was only assumed where RMW_IMPLEMENTATION is unset
            from rclpy.utilities import get_rmw_implementation_identifier

            why = in_process.unavailable(rmw=get_rmw_implementation_identifier())
            if why is None:
                router = in_process.InProcessRouter()
                node_classes = [router.routed(c) for c in node_classes]
            else:
                in_process_off(label, why)
        # Until the nodes are up Ctrl-C and TERM (as run_pipeline.sh sends) raise KeyboardInterrupt (a
        # constructor may wait for a service); while spinning they only set a flag seen within 0.1 s, so
        # that no callback is cut short and every node's close() runs with a valid context.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
        start_parent_watch(log=lambda text: print(text, file=sys.stderr, flush=True))  # SIGINT if the launcher dies
        staging = rclpy.get_global_executor()
        for node_class in node_classes:
            constructing = node_class
            nodes.append(node_class())
            # A later constructor may call a service of an earlier node (task_manager reads iiwa_sim's
            # parameters with rclpy.spin_until_future_complete, i.e. the global executor): serve it there.
            staging.add_node(nodes[-1])
        constructing = None
        check_overrides(nodes)  # a misspelled parameter must not run with the default
        for node in nodes:
            staging.remove_node(node)
        if profile is not None:  # the participant has read it (rmw creates it with the first node)
            profile.close()
        freeze_start_up_objects()
        spinner = make_executor(kind)

        def on_signal(signum, frame):
            stop["flag"] = True
            spinner.wake()

        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)
        for node in nodes:
            spinner.add_node(node)
        if router is not None:  # (signals only set the flag now: no delivery is cut short)
            router.start()
        # Short waits, so that the flag is seen within 0.1 s even by nodes with no timer.
        exits = exit_requests(nodes)  # (looked up once: the loop turns once per callback)
        while rclpy.ok() and not stop["flag"] and not any(e.is_set() for e in exits):
            spinner.spin_once(timeout_sec=0.1)
        if router is not None and router.failure is not None:  # a node published from a thread of its own
            raise router.failure
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - reported (one line or traceback), then every node is closed
        owner = failing_node(exc, nodes) or getattr(exc, "node", None)  # (in_process: a publish off-thread)
        name = (owner.get_name() if owner is not None else node_name(constructing) if constructing is not None
                else label)
        if isinstance(exc, user_errors()):
            rc = report_user_error(name, exc)
        else:
            traceback.print_exception(exc)
            rc = 1
        failed = name
    finally:
        # a second Ctrl-C / TERM while closing is ignored: every node's close() and the shutdown still run
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if spinner is not None:  # first: no callback runs while (or after) a node closes
            spinner.shutdown()
        if router is not None:  # nor an in-process delivery: what a node publishes on closing goes to DDS only
            router.stop()
            print(f"{label}: {router.delivered} messages delivered in-process", file=sys.stderr, flush=True)
        for node in nodes:  # each one, even when another's close fails
            try:
                close = getattr(node, "close", None)
                if close is not None:
                    close()
            except Exception as exc:  # noqa: BLE001 - one line, the others still close
                print(f"{node.get_name()}: error while closing: {exc}", file=sys.stderr, flush=True)
                rc = rc or 1
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
        if profile is not None:
            profile.close()
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if failed is not None and group is not None:  # last, after the other nodes' closing lines
        print(FAILED_LINE.format(group=group, node=failed), file=sys.stderr, flush=True)
    return rc


def spin_node(node_class, args=None, executor: str | None = None) -> int:
    """Create ``node_class()``, spin it until shutdown and clean up; return an exit code."""
    return spin_nodes([node_class], args=args, executor=executor)


def node_name(node_class, node=None) -> str:
    """The node's name; before it has one (its constructor failed), its module's (= its default name)."""
    return node.get_name() if node is not None else node_class.__module__.rpartition(".")[2]


def node_entry(node_class):
    """Build a console-script ``main`` for ``node_class`` (``main.node_class`` is the class)."""

    def main(args=None):
        sys.exit(spin_node(node_class, args=args))

    main.__doc__ = f"Run the {node_class.__name__} node."
    main.node_class = node_class
    return main
