"""Exit when the launcher dies: a watchdog on the parent process named by ``GESTURE_HRI_PARENT_PID``.

scripts/run_pipeline.sh starts every node in its own session (so that Ctrl-C
reaches only the script) and sets ``GESTURE_HRI_PARENT_PID`` to its own PID. A
script killed by any signal, SIGKILL included, cannot stop its children; the
child sees it instead: its parent PID changes (it is re-parented) or the named
process is gone. It then interrupts itself with SIGINT, as the script would
have done, so the node shuts down cleanly; if it is still alive after
``GRACE_S`` it exits hard. No ROS import: the monitor and bag recorder use it too.
"""
import os
import signal
import threading
import time

from gesture_hri.processes import process_alive

ENV_VAR = "GESTURE_HRI_PARENT_PID"
POLL_S = 0.2
GRACE_S = 10.0


def parent_pid_from_env() -> int | None:
    """The PID in ``GESTURE_HRI_PARENT_PID`` (removed from the environment: it is for this process only)."""
    value = os.environ.pop(ENV_VAR, "").strip()
    if not value:
        return None
    try:
        pid = int(value)
    except ValueError:
        raise SystemExit(f"error: {ENV_VAR}={value!r}: expected a process id") from None
    if pid <= 1:
        raise SystemExit(f"error: {ENV_VAR}={value!r}: expected a process id > 1")
    return pid


def parent_alive(pid: int, started_as_child: bool) -> bool:
    """True while process ``pid`` runs (and is still our parent, when it was at the start)."""
    if started_as_child and os.getppid() != pid:
        return False
    return process_alive(pid)



def start_parent_watch(pid: int | None = None, log=None) -> threading.Thread | None:
    """Watch ``pid`` (default: from the environment) in a daemon thread; None when there is nothing to watch.

    When it dies this process gets SIGINT (Ctrl-C: a clean shutdown), and is
    ended with ``os._exit(1)`` if it has not exited ``GRACE_S`` later.
    """
    pid = parent_pid_from_env() if pid is None else pid
    if pid is None:
        return None
    started_as_child = os.getppid() == pid

    def watch():
        while parent_alive(pid, started_as_child):
            time.sleep(POLL_S)
        if log is not None:
            log(f"launcher (pid {pid}) is gone: shutting down")
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(GRACE_S)
        os._exit(1)

    thread = threading.Thread(target=watch, name="parent-watch", daemon=True)
    thread.start()
    return thread
