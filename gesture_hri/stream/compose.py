"""Compose a scenario into continuous glove (100 Hz) and tracker (120 Hz) streams with ground truth.

The hand is modelled as one continuous 28-channel signal on a 100 Hz "hand"
timeline (the rate of the UC2017 recordings): static holds (a recorded SG frame
held, with tremor), dynamic gestures (a recorded or synthetic DG sample placed
at the current hand position and heading), idle pauses and minimum-jerk
transitions (movement epenthesis) between them. Each sensor samples that signal
(shape-preserving PCHIP interpolation) at its own clock's timestamps - nominal
period plus bounded jitter, the tracker with a constant offset - and adds white
measurement noise. See docs/streams.md.
"""
import logging
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.signal import butter, sosfilt

from gesture_hri import channels
from gesture_hri.stream.conversions import NS_PER_S, unwrap_degrees, wrap_degrees
from gesture_hri.stream.scenario import Item, Scenario, ScenarioError, load_scenario

HAND_RATE_HZ = channels.GLOVE_RATE_HZ
"""Rate of the composed hand signal: the rate the UC2017 gestures were recorded at."""

# Ground-truth phases (values of gesture_hri_msgs/msg/GroundTruth).
IDLE, STATIC, DYNAMIC, TRANSITION = 0, 1, 2, 3
PHASE_NAMES = ("IDLE", "STATIC", "DYNAMIC", "TRANSITION")

_ANGLES = [channels.YAW, channels.PITCH, channels.ROLL]
_WRAPPED = [channels.YAW, channels.ROLL]  # pitch stays within [-90, 90]
_TREMOR_BURN_IN = 200


@dataclass(frozen=True)
class GestureEvent:
    """One gesture of a composed stream; stamps (ns) of its first and last hand frame."""

    index: int
    label: str
    kind: str  # "static" or "dynamic"
    start_stamp: int
    end_stamp: int
    subject: int
    sample: int  # index of the SG frame / DG sample in the data set it came from
    source_subject: int  # subject id of that sample in its data set (synthetic DG ids differ)


@dataclass
class FrameTruth:
    """Per-glove-frame ground truth (the fields of gesture_hri_msgs/msg/GroundTruth)."""

    phase: np.ndarray  # (n,) uint8: IDLE, STATIC, DYNAMIC, TRANSITION
    label: np.ndarray  # (n,) object: "SG5", "DG3", "" when idle or in transition
    gesture_index: np.ndarray  # (n,) int32, -1 when none
    completion: np.ndarray  # (n,) float32, fraction of the dynamic gesture elapsed, 0 otherwise
    subject: np.ndarray  # (n,) object: performer's subject id as text

    def __len__(self) -> int:
        return len(self.phase)


@dataclass
class ComposedStream:
    """Sensor streams of a composed scenario. Stamps are int64 nanoseconds (sensor times)."""

    name: str
    glove_stamps: np.ndarray  # (n,) int64
    glove: np.ndarray  # (n, 22) raw 0..255
    tracker_stamps: np.ndarray  # (m,) int64
    tracker: np.ndarray  # (m, 6) x y z (cm), yaw pitch roll (deg, intrinsic ZYX; yaw, roll in [-180, 180))
    truth: FrameTruth
    events: list[GestureEvent]
    dynamic_source: str = ""  # "uc2017", "synthetic (generated)", "synthetic (file ...)"
    subject_map: dict = field(default_factory=dict)  # scenario subject -> DG data subject
    hand_stamps: np.ndarray | None = None  # (k,) int64, the noise-free 100 Hz hand signal
    hand: np.ndarray | None = None  # (k, 28), yaw and roll unwrapped

    @property
    def start_ns(self) -> int:
        """Earliest sensor stamp."""
        firsts = [int(s[0]) for s in (self.glove_stamps, self.tracker_stamps) if len(s)]
        return min(firsts) if firsts else 0

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sensor stamp."""
        lasts = [int(s[-1]) for s in (self.glove_stamps, self.tracker_stamps) if len(s)]
        return (max(lasts) - self.start_ns) / NS_PER_S if lasts else 0.0

    def summary(self) -> str:
        """A few lines describing the stream."""
        def rate(stamps):
            return (len(stamps) - 1) / ((stamps[-1] - stamps[0]) / NS_PER_S) if len(stamps) > 1 else 0.0

        counts = {name: int(np.sum(self.truth.phase == k)) for k, name in enumerate(PHASE_NAMES)}
        n_static = sum(e.kind == "static" for e in self.events)
        return "\n".join([
            f"stream {self.name!r}: {self.duration_s:.2f} s, {len(self.events)} gestures "
            f"({n_static} static, {len(self.events) - n_static} dynamic)",
            f"  glove:   {len(self.glove_stamps)} frames, mean rate {rate(self.glove_stamps):.3f} Hz",
            f"  tracker: {len(self.tracker_stamps)} frames, mean rate {rate(self.tracker_stamps):.3f} Hz",
            "  glove frames per phase: " + ", ".join(f"{k} {v}" for k, v in counts.items()),
            f"  dynamic gestures from: {self.dynamic_source}",
        ])


def load_gesture_data(data_dir=None, synthetic_seed: int = 1):
    """(StaticSet, DynamicSet, description of the DG source) for composing streams.

    Static gestures: the UC2017 SG24 file, or the SYNTHETIC static set when no UC2017
    file is on the machine (announced; see gesture_hri.data.sources.static_data). A
    ``data_dir`` without the files is an error. The DG10 file is used when the data
    directory has one, else the synthetic generator (seeded with ``synthetic_seed``)
    provides the dynamic gestures, with hand shapes from the static set.
    """
    from gesture_hri.data.locate import dynamic_file
    from gesture_hri.data.sources import locate_data_dir, static_data
    from gesture_hri.data.synthetic import generate_dynamic
    from gesture_hri.data.uc2017 import load_dynamic

    static_set = static_data(data_dir)
    directory = locate_data_dir(data_dir)
    path = dynamic_file(directory) if directory is not None else None
    if path is not None:
        dynamic_set = load_dynamic(path)
        source = f"synthetic (file {path})" if dynamic_set.synthetic else f"uc2017 ({path})"
    else:
        dynamic_set = generate_dynamic(seed=synthetic_seed, static_set=static_set)
        shapes = ", SYNTHETIC static hand shapes" if static_set.synthetic else ""
        source = f"synthetic (generated, seed {synthetic_seed}{shapes})"
    return static_set, dynamic_set, source


def _on_synthetic_subjects(scenario: Scenario, static_set) -> Scenario:
    """``scenario`` with its subjects replaced by the SYNTHETIC static set's subjects, in order.

    Scenarios name UC2017 subject ids; on synthetic data (ids 201..) the k-th
    scenario subject is played by the k-th synthetic subject.
    """
    synthetic_ids = sorted(int(s) for s in np.unique(static_set.subjects))
    if all(s in synthetic_ids for s in scenario.subjects):
        return scenario
    if len(scenario.subjects) > len(synthetic_ids):
        raise ScenarioError(f"{scenario.source}: subjects: {len(scenario.subjects)} subjects, the synthetic "
                            f"static set has {len(synthetic_ids)}")
    mapping = dict(zip(scenario.subjects, synthetic_ids))
    logging.getLogger(__name__).warning(
        "SYNTHETIC static data: scenario subjects %s are played by synthetic subjects %s",
        list(mapping), list(mapping.values()))
    items = tuple(replace(i, subject=mapping[i.subject]) if i.subject is not None else i for i in scenario.items)
    return replace(scenario, subjects=tuple(mapping.values()), items=items)


def compose(scenario, data_dir=None, *, static_set=None, dynamic_set=None, dynamic_source=None) -> ComposedStream:
    """Compose ``scenario`` (Scenario, dict, file path or shipped name) into sensor streams.

    Gesture data come from ``data_dir`` (see :func:`load_gesture_data`) unless
    ``static_set`` and ``dynamic_set`` are given. On a SYNTHETIC static set the
    scenario's subjects are mapped onto the synthetic subjects.
    """
    scenario = load_scenario(scenario)
    if static_set is None or dynamic_set is None:
        loaded_static, loaded_dynamic, loaded_source = load_gesture_data(data_dir, scenario.synthetic_seed)
        static_set = static_set if static_set is not None else loaded_static
        if dynamic_set is None:
            dynamic_set, dynamic_source = loaded_dynamic, loaded_source
    if dynamic_source is None:
        dynamic_source = "synthetic" if dynamic_set.synthetic else "uc2017"
    if getattr(static_set, "synthetic", False):
        scenario = _on_synthetic_subjects(scenario, static_set)
    return _Composer(scenario, static_set, dynamic_set, dynamic_source).run()


def minimum_jerk(tau) -> np.ndarray:
    """Minimum-jerk position profile 10t^3 - 15t^4 + 6t^5 for t in [0, 1]."""
    tau = np.asarray(tau, dtype=float)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def transition_frames(start: np.ndarray, end: np.ndarray, n: int) -> np.ndarray:
    """``n`` frames strictly between ``start`` and ``end`` along a minimum-jerk profile.

    Yaw and roll take the short way round (``end`` may be given wrapped).
    """
    end = np.array(end, dtype=float)
    end[_WRAPPED] = start[_WRAPPED] + wrap_degrees(end[_WRAPPED] - start[_WRAPPED])
    s = minimum_jerk(np.arange(1, n + 1) / (n + 1))[:, None]
    return start + s * (end - start)


def place_dynamic(sample: np.ndarray, position_cm, yaw_deg: float) -> np.ndarray:
    """A DG sample moved into the world so that it starts at ``position_cm`` with heading ``yaw_deg``.

    The inverse of the paper's local-frame transform: frames are rotated about
    the vertical axis by ``yaw_deg - yaw_0`` and translated so the first frame
    sits at ``position_cm``; yaw is offset by the same angle, pitch, roll and
    glove are kept. The local-frame view of the placed gesture equals that of
    the recorded one.
    """
    sample = np.asarray(sample, dtype=float)
    out = sample.copy()
    yaw = unwrap_degrees(sample[:, channels.YAW])
    delta = np.radians(yaw_deg - yaw[0])
    c, s = np.cos(delta), np.sin(delta)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    relative = sample[:, channels.POSITION] - sample[0, channels.POSITION]
    out[:, channels.POSITION] = np.asarray(position_cm, dtype=float) + relative @ rotation.T
    out[:, channels.YAW] = yaw_deg + (yaw - yaw[0])
    out[:, channels.ROLL] = unwrap_degrees(sample[:, channels.ROLL])
    return out


@dataclass
class _Segment:
    phase: int
    frames: np.ndarray  # (k, 28) on the hand timeline
    label: str = ""
    gesture_index: int = -1
    subject: int | None = None
    item: Item | None = None
    sample: int = -1
    source_subject: int = -1


def segment_composer(scenario, static_set, dynamic_set, dynamic_source: str = "") -> "_Composer":
    """The composer of ``scenario`` for building a hand signal piece by piece (the live operator,
    gesture_hri.operator.hand): its gesture, transition and hold segments, sensor clocks and noise."""
    scenario = load_scenario(scenario)
    if getattr(static_set, "synthetic", False):
        scenario = _on_synthetic_subjects(scenario, static_set)
    return _Composer(scenario, static_set, dynamic_set, dynamic_source)


class _Composer:
    """Builds the hand signal segment by segment, then samples the two sensor clocks."""

    def __init__(self, scenario: Scenario, static_set, dynamic_set, dynamic_source: str):
        self.sc = scenario
        self.static_set = static_set
        self.dynamic_set = dynamic_set
        self.dynamic_source = dynamic_source
        choice, timing, noise, tremor = np.random.SeedSequence(scenario.seed).spawn(4)
        self.rng_choice = np.random.default_rng(choice)
        self.rng_timing = np.random.default_rng(timing)
        self.rng_noise = np.random.default_rng(noise)
        self.rng_tremor = np.random.default_rng(tremor)
        self.subject_map = self._map_subjects()
        self._check_classes()
        self.home = np.array(scenario.start_position_cm, dtype=float)

    # -- data selection ---------------------------------------------------------------

    def _map_subjects(self) -> dict:
        static_ids = sorted({int(s) for s in np.unique(self.static_set.subjects)})
        for s in self.sc.subjects:
            if s not in static_ids:
                raise ScenarioError(
                    f"{self.sc.source}: subjects: subject {s} not in the static data (subjects {static_ids})")
        dg_ids = sorted({int(s) for s in np.unique(self.dynamic_set.subjects)})
        if self.sc.dg_subjects is not None:
            for s in self.sc.dg_subjects:
                if s not in dg_ids:
                    raise ScenarioError(
                        f"{self.sc.source}: dg_subjects: subject {s} not in the dynamic data (subjects {dg_ids})")
            return dict(zip(self.sc.subjects, self.sc.dg_subjects))
        if all(s in dg_ids for s in self.sc.subjects):
            return {s: s for s in self.sc.subjects}
        return {s: dg_ids[k % len(dg_ids)] for k, s in enumerate(self.sc.subjects)}

    def _check_classes(self) -> None:
        for item in self.sc.items:
            if item.kind == "static" and item.label not in self.static_set.class_names:
                raise ScenarioError(f"{self.sc.source}: {item.where}: {item.label} not in the static data")
            if item.kind == "dynamic" and item.label not in self.dynamic_set.class_names:
                raise ScenarioError(f"{self.sc.source}: {item.where}: {item.label} not in the dynamic data")

    def _pick(self, labels, subjects, class_names, label: str, subject: int, item: Item, what: str) -> int:
        cls = class_names.index(label) + 1
        candidates = np.flatnonzero((labels == cls) & (subjects == subject))
        if candidates.size == 0:
            raise ScenarioError(f"{self.sc.source}: {item.where}: no {what} sample of {label} for subject {subject}")
        return int(self.rng_choice.choice(candidates))

    def _duration_frames(self, low_high) -> int:
        low, high = low_high
        seconds = low if low == high else self.rng_timing.uniform(low, high)
        return int(round(seconds * HAND_RATE_HZ))

    # -- hand signal --------------------------------------------------------------------

    def _next_pose(self, current: np.ndarray | None) -> tuple[np.ndarray, float]:
        """Where the next gesture starts: pulled part of the way home, plus a random move and turn."""
        if current is None:
            return self.home.copy(), self.sc.start_yaw_deg
        tr = self.sc.transition
        position = current[channels.POSITION] + tr.home_pull * (self.home - current[channels.POSITION])
        distance = self.rng_timing.uniform(*tr.move_cm)
        direction = self.rng_timing.normal(size=3)
        position = position + distance * direction / np.linalg.norm(direction)
        yaw = current[channels.YAW] + tr.home_pull * wrap_degrees(self.sc.start_yaw_deg - current[channels.YAW])
        yaw += self.rng_timing.choice([-1.0, 1.0]) * self.rng_timing.uniform(*tr.turn_deg)
        return position, float(yaw)

    def _gesture_frames(self, item: Item, subject: int, current: np.ndarray | None) -> _Segment:
        position, yaw = self._next_pose(current)
        if item.kind == "static":
            ds = self.static_set
            index = self._pick(ds.labels, ds.subjects, ds.class_names, item.label, subject, item, "static")
            frame = ds.frames[index].copy()
            frame[channels.POSITION] = position
            frame[channels.YAW] = yaw
            if current is not None:
                roll = current[channels.ROLL]
                frame[channels.ROLL] = roll + wrap_degrees(frame[channels.ROLL] - roll)
            n = max(1, self._duration_frames(item.duration_s))
            frames = np.repeat(frame[None, :], n, axis=0)
            frames = frames + self._tremor(n)
            return _Segment(STATIC, frames, item.label, -1, subject, item, index, subject)
        ds = self.dynamic_set
        source_subject = self.subject_map[subject]
        index = self._pick(ds.labels, ds.subjects, ds.class_names, item.label, source_subject, item, "dynamic")
        frames = place_dynamic(ds.samples[index], position, yaw)
        if current is not None:
            roll_shift = wrap_degrees(frames[0, channels.ROLL] - current[channels.ROLL]) - (
                frames[0, channels.ROLL] - current[channels.ROLL])
            frames[:, channels.ROLL] += roll_shift
        return _Segment(DYNAMIC, frames, item.label, -1, subject, item, index, source_subject)

    def _tremor(self, n: int) -> np.ndarray:
        """Band-limited (low-pass) tremor of ``n`` hand frames, tapered to zero at both ends."""
        tm = self.sc.tremor
        stds = np.zeros(channels.N_CHANNELS)
        stds[channels.GLOVE] = tm.glove_std
        stds[channels.POSITION] = tm.position_std_cm
        stds[_ANGLES] = tm.angle_std_deg
        if not stds.any() or n < 3:
            return np.zeros((n, channels.N_CHANNELS))
        sos = butter(2, tm.cutoff_hz, fs=HAND_RATE_HZ, output="sos")
        white = self.rng_tremor.normal(size=(n + _TREMOR_BURN_IN, channels.N_CHANNELS))
        smooth = sosfilt(sos, white, axis=0)[_TREMOR_BURN_IN:]
        smooth /= smooth.std(axis=0) + 1e-12
        taper = np.sin(np.linspace(0.0, np.pi, n)) ** 0.25
        return smooth * stds * taper[:, None]

    def _build_hand(self) -> list[_Segment]:
        segments: list[_Segment] = []
        pending_idle: list[Item] = []
        current = None
        gesture_index = 0
        n_checked = n_frames = 0
        for item in self.sc.items:
            if item.kind == "idle":
                if current is None:
                    pending_idle.append(item)
                else:
                    segments.append(self._idle(item, current))
                continue
            subject = item.subject if item.subject is not None else int(self.rng_choice.choice(self.sc.subjects))
            gesture = self._gesture_frames(item, subject, current)
            gesture.gesture_index = gesture_index
            gesture_index += 1
            first = gesture.frames[0]
            if current is None:
                segments.extend(self._idle(i, first, subject) for i in pending_idle)
            else:
                n = max(1, self._duration_frames(self.sc.transition.duration_s))
                segments.append(_Segment(TRANSITION, transition_frames(current, first, n), subject=subject))
            segments.append(gesture)
            current = gesture.frames[-1]
            if gesture.phase == DYNAMIC and self.sc.transition.rest_after_dynamic_s[1] > 0:
                segments.append(self._hold(self.sc.transition.rest_after_dynamic_s, current, subject))
            n_frames = self._check_duration(segments, n_checked, n_frames, item)
            n_checked = len(segments)
        return [s for s in segments if len(s.frames)]

    def _check_duration(self, segments: list[_Segment], n_checked: int, n_frames: int, item: Item) -> int:
        """Hand frames so far (``n_frames`` + those of the segments after ``n_checked``); ScenarioError as
        soon as the hand signal is longer than the scenario's max_duration_s."""
        n_frames += sum(len(s.frames) for s in segments[n_checked:])
        seconds = n_frames / HAND_RATE_HZ
        if seconds > self.sc.max_duration_s:
            raise ScenarioError(f"{self.sc.source}: {item.where}: the stream reaches {seconds:.0f} s here, above the "
                                f"limit of {self.sc.max_duration_s:.0f} s (max_duration_s)")
        return n_frames

    def _idle(self, item: Item, frame: np.ndarray, subject: int | None = None) -> _Segment:
        return self._hold(item.duration_s, frame, subject, item)

    def _hold(self, duration_s, frame: np.ndarray, subject: int | None, item: Item | None = None) -> _Segment:
        """``frame`` held (with tremor) for a duration drawn from ``duration_s``: an IDLE segment."""
        n = self._duration_frames(duration_s)
        return _Segment(IDLE, np.repeat(frame[None, :], n, axis=0) + self._tremor(n), subject=subject, item=item)

    # -- sensors --------------------------------------------------------------------------

    def _clock(self, spec, end_s: float) -> np.ndarray:
        """Relative sample times (s) of a sensor clock: offset + k * period + U(-jitter, jitter)."""
        n = int(np.floor((end_s - spec.clock_offset_ms / 1e3) * spec.rate_hz + 1e-9)) + 1
        return self.clock_ticks(spec, 0, n)

    def clock_ticks(self, spec, first: int, n: int) -> np.ndarray:
        """Relative times (s) of ticks ``first`` .. ``first + n - 1`` of a sensor clock (jitter drawn now)."""
        if n < 1:
            return np.zeros(0)
        jitter = self.rng_timing.uniform(-1.0, 1.0, n) * spec.jitter_ms / 1e3
        return spec.clock_offset_ms / 1e3 + (first + np.arange(n)) / spec.rate_hz + jitter

    def glove_readings(self, glove: np.ndarray) -> np.ndarray:
        """Glove sensor values of the hand signal's glove channels: white noise, clipped (and quantised)."""
        glove = glove + self.rng_noise.normal(0.0, self.sc.noise.glove_std, glove.shape)
        glove = np.clip(glove, *channels.GLOVE_RANGE)
        return np.round(glove) if self.sc.quantize_glove else glove

    def tracker_readings(self, tracker: np.ndarray) -> np.ndarray:
        """Tracker values of the hand signal's tracker channels: white noise, pitch clipped, yaw and roll wrapped."""
        noise = self.sc.noise
        tracker = np.array(tracker, dtype=float)
        tracker[:, 0:3] += self.rng_noise.normal(0.0, noise.position_std_cm, (len(tracker), 3))
        tracker[:, 3:6] += self.rng_noise.normal(0.0, noise.angle_std_deg, (len(tracker), 3))
        tracker[:, channels.PITCH] = np.clip(tracker[:, channels.PITCH], -90.0, 90.0)
        tracker[:, _WRAPPED] = wrap_degrees(tracker[:, _WRAPPED])
        return tracker

    def run(self) -> ComposedStream:
        segments = self._build_hand()
        hand = np.concatenate([s.frames for s in segments])
        hand[:, _WRAPPED] = unwrap_degrees(hand[:, _WRAPPED])
        k = len(hand)
        hand_t = np.arange(k) / HAND_RATE_HZ
        end_s = hand_t[-1]
        start_ns = self.sc.start_time_ns

        def to_ns(t):
            return start_ns + np.round(np.asarray(t) * NS_PER_S).astype(np.int64)

        def signal(t):
            return PchipInterpolator(hand_t, hand, axis=0)(t) if k > 1 else np.repeat(hand, len(t), axis=0)

        glove_t = self._clock(self.sc.glove, end_s)
        tracker_t = self._clock(self.sc.tracker, end_s)
        glove = self.glove_readings(signal(np.clip(glove_t, 0.0, end_s))[:, channels.GLOVE])
        tracker = self.tracker_readings(signal(np.clip(tracker_t, 0.0, end_s))[:, channels.TRACKER])

        truth, events = self._truth(segments, glove_t, to_ns)
        return ComposedStream(
            name=self.sc.name,
            glove_stamps=to_ns(glove_t),
            glove=glove,
            tracker_stamps=to_ns(tracker_t),
            tracker=tracker,
            truth=truth,
            events=events,
            dynamic_source=self.dynamic_source,
            subject_map=dict(self.subject_map),
            hand_stamps=to_ns(hand_t),
            hand=hand,
        )

    def _truth(self, segments: list[_Segment], glove_t: np.ndarray, to_ns):
        """Per-glove-frame truth (nearest hand frame's segment) and the gesture events."""
        bounds = np.cumsum([0] + [len(s.frames) for s in segments])
        nearest = np.clip(np.round(glove_t * HAND_RATE_HZ).astype(int), 0, bounds[-1] - 1)
        seg_of = np.searchsorted(bounds, nearest, side="right") - 1
        subjects = self._segment_subjects(segments)
        phase = np.array([s.phase for s in segments], dtype=np.uint8)[seg_of]
        label = np.array([s.label for s in segments], dtype=object)[seg_of]
        index = np.array([s.gesture_index for s in segments], dtype=np.int32)[seg_of]
        subject = np.array(subjects, dtype=object)[seg_of]
        completion = np.zeros(len(glove_t), dtype=np.float32)
        events = []
        for j, seg in enumerate(segments):
            if seg.phase not in (STATIC, DYNAMIC):
                continue
            first, last = bounds[j] / HAND_RATE_HZ, (bounds[j + 1] - 1) / HAND_RATE_HZ
            if seg.phase == DYNAMIC:
                here = seg_of == j
                span = max(last - first, 1.0 / HAND_RATE_HZ)
                completion[here] = np.clip((glove_t[here] - first) / span, 0.0, 1.0)
            events.append(GestureEvent(
                seg.gesture_index, seg.label, "static" if seg.phase == STATIC else "dynamic",
                int(to_ns(first)), int(to_ns(last)), int(seg.subject), seg.sample, seg.source_subject,
            ))
        return FrameTruth(phase, label, index, completion, subject), events

    @staticmethod
    def _segment_subjects(segments: list[_Segment]) -> list[str]:
        """Subject text per segment; idle pauses take the previous performer (else the next)."""
        out = [str(s.subject) if s.subject is not None else "" for s in segments]
        last = ""
        for j, s in enumerate(segments):
            if out[j]:
                last = out[j]
            elif s.phase == IDLE:
                out[j] = last
        nxt = ""
        for j in range(len(segments) - 1, -1, -1):
            if out[j]:
                nxt = out[j]
            else:
                out[j] = nxt
        return out
