"""Base class of the driver nodes: replays one stream of a recording at its recorded times."""
from __future__ import annotations

import threading
import time

from rclpy.node import Node

from gesture_hri.replay import ReplayClock, load_recording, sleep_until
from gesture_hri.ros.params import declare


class ReplayDriver(Node):
    """Loads a recording (bag or scenario) and publishes frames from a pacing thread.

    Subclasses implement :meth:`frames` (the stream's recorded stamps and payloads)
    and :meth:`publish_frame`. Both drivers of a session compute the same origin
    from the recording and start at the same wall time (``start_at``), so their
    streams stay aligned although they are separate processes.
    """

    def __init__(self, name: str):
        super().__init__(name)
        self.bag = declare(self, "bag", "", "rosbag2 bag to replay (exclusive with scenario)")
        self.scenario = declare(self, "scenario", "", "scenario YAML (or name in params/scenarios) to compose and replay")
        self.data_dir = declare(self, "data_dir", "", "UC2017 data directory for composing ('' = default search)")
        self.rate = declare(self, "rate", 1.0, "replay speed factor (1 = real time)", range_=(0.01, 1000.0))
        self.start_at = declare(self, "start_at", 0.0, "wall time (epoch s) of the first frame; 0 = now + start_delay")
        self.start_delay = declare(self, "start_delay", 1.0, "seconds to wait before replaying when start_at is 0")
        self.exit_when_done = declare(self, "exit_when_done", False, "shut the node down after the last frame")
        self.loop = declare(self, "loop", False, "replay the recording again and again (stamps keep increasing)")
        self.published = 0
        self._stop = threading.Event()
        self._thread = None
        if not (self.bag or self.scenario):
            self.get_logger().info("no bag or scenario given: idle (live input expected from hardware)")
            return
        recording = load_recording(bag=self.bag or None, scenario=self.scenario or None,
                                   data_dir=self.data_dir or None)
        self.recording = recording
        start_wall = int(self.start_at * 1e9) if self.start_at > 0 else time.time_ns() + int(self.start_delay * 1e9)
        self.clock = ReplayClock(recording.t0_ns, start_wall, self.rate)
        self.setup_stream(recording)
        self._thread = threading.Thread(target=self._run, name=f"{name}_replay", daemon=True)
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
            time.sleep(0.5)
            self.context.try_shutdown()

    def close(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
