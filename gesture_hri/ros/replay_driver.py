"""Base class of the driver nodes: replays one stream of a recording at its recorded times."""
from __future__ import annotations

import threading
import time

from builtin_interfaces.msg import Time
from rclpy.node import Node

from gesture_hri.replay import ReplayClock, load_recording, sleep_until
from gesture_hri.ros import qos
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import to_ns

# The start time of an armed replay (``wait_for_start``): wall time of the first frame, latched,
# sent once by whoever starts the run (the run script's monitor) when every node is up.
START_TOPIC = "replay/start"


class ReplayDriver(Node):
    """Loads a recording (bag or scenario) and publishes frames from a pacing thread.

    Subclasses implement :meth:`frames` (the stream's recorded stamps and payloads)
    and :meth:`publish_frame`, and create the stream's publisher as ``self.pub`` in
    :meth:`setup_stream`. Both drivers of a session compute the same origin
    from the recording and start at the same wall time (``start_at``, or the time that
    arrives on ``replay/start`` when ``wait_for_start`` is set), so their streams stay
    aligned although they are separate processes.
    """

    def __init__(self, name: str):
        super().__init__(name)
        # read at start-up only (read-only: a new value would not apply)
        ro = {"read_only": True}
        self.bag = declare(self, "bag", "", "rosbag2 bag to replay (exclusive with scenario)", **ro)
        self.scenario = declare(self, "scenario", "", "scenario YAML (or name in params/scenarios) to compose and "
                                "replay", **ro)
        self.data_dir = declare(self, "data_dir", "", "UC2017 data directory for composing ('' = default search)",
                                **ro)
        self.rate = declare(self, "rate", 1.0, "replay speed factor (1 = real time)", range_=(0.01, 1000.0), **ro)
        self.start_at = declare(self, "start_at", 0.0, "wall time (epoch s) of the first frame; 0 = now + "
                                "start_delay", **ro)
        self.start_delay = declare(self, "start_delay", 1.0, "seconds to wait before replaying when start_at is 0",
                                   **ro)
        self.wait_for_start = declare(self, "wait_for_start", False,
                                      "load the recording, then, once its stream has a reader, hold the replay until "
                                      "its start time arrives on "
                                      f"{START_TOPIC} (builtin_interfaces/Time, latched); start_at and start_delay "
                                      "are not used", read_only=True)
        self.exit_when_done = declare(self, "exit_when_done", False, "shut the node down after the last frame", **ro)
        self.loop = declare(self, "loop", False, "replay the recording again and again (stamps keep increasing)", **ro)
        self.published = 0
        self.exit_requested = threading.Event()  # set after the last frame with exit_when_done (node_main ends)
        self._stop = threading.Event()
        self._thread = None
        if not (self.bag or self.scenario):
            self.get_logger().info("no bag or scenario given: idle (live input expected from hardware)")
            return
        recording = load_recording(bag=self.bag or None, scenario=self.scenario or None,
                                   data_dir=self.data_dir or None)
        self.recording = recording
        self.setup_stream(recording)
        if self.wait_for_start:
            # armed once the stream has a matched reader: a subscriber to the start topic is then
            # also a driver whose first frame reaches its consumer (the monitor waits for both drivers)
            self._start_sub = None
            self._arm_timer = self.create_timer(0.05, self._arm)
            self.get_logger().info(f"{recording.source} loaded: waiting for a reader of {self.pub.topic_name}, "
                                   f"then for the start time on {START_TOPIC}")
        else:
            self.start(int(self.start_at * 1e9) if self.start_at > 0 else time.time_ns() + int(self.start_delay * 1e9))

    def _arm(self):
        if self.pub.get_subscription_count() == 0:
            return
        self._arm_timer.cancel()
        self._start_sub = self.create_subscription(Time, START_TOPIC, self.on_start, qos.LATCHED)
        self.get_logger().info(f"{self.pub.topic_name} has a reader: waiting for the start time on {START_TOPIC}")

    def on_start(self, msg: Time):
        start_ns = to_ns(msg)
        if self._thread is not None:
            self.get_logger().warning(f"start time {start_ns * 1e-9:.3f} ignored: the replay has started already",
                                      throttle_duration_sec=10.0)
        elif start_ns <= 0:
            self.get_logger().warning(f"start time {start_ns} ignored: not a wall time", throttle_duration_sec=10.0)
        else:
            self.start(start_ns)

    def start(self, start_wall_ns: int) -> None:
        """Replay from ``start_wall_ns`` (wall time of the first frame) in the pacing thread."""
        self.clock = ReplayClock(self.recording.t0_ns, start_wall_ns, self.rate)
        self._thread = threading.Thread(target=self._run, name=f"{self.get_name()}_replay", daemon=True)
        self._thread.start()

    def setup_stream(self, recording) -> None:
        """Create publishers and prepare the stream (subclasses)."""
        raise NotImplementedError

    def frames(self):
        """Iterate over (recorded_stamp_ns, payload) of this driver's stream (subclasses)."""
        raise NotImplementedError

    def publish_frame(self, stamp_ns: int, payload) -> None:
        """Publish one frame stamped ``stamp_ns`` (subclasses)."""
        raise NotImplementedError

    def _run(self):
        frames = list(self.frames())
        self.get_logger().info(
            f"replaying {len(frames)} frames from {self.recording.source} at rate {self.rate:g}"
        )
        late_s = (time.time_ns() - self.clock.start_wall_ns) * 1e-9
        if late_s > 0:
            self.get_logger().warning(
                f"replay start is {late_s:.3f} s in the past: frames due before now go out at once")
        clock = self.clock
        # A loop restarts one nominal glove period after the recording's end.
        loop_ns = int(self.recording.duration_s * 1e9) + 10_000_000
        while True:
            for stamp, payload in frames:
                if not sleep_until(clock.due_ns(stamp), stop=self._stop.is_set):
                    return
                self.publish_frame(clock.out_stamp_ns(stamp), payload)
                self.published += 1
            if not self.loop:
                break
            clock = clock.next_loop(loop_ns)
        self.get_logger().info(f"replay done: {self.published} frames published")
        if self.exit_when_done:
            self._stop.wait(0.5)  # the last frames' delivery
            self.exit_requested.set()

    def close(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
