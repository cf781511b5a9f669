"""Scenarios: what a composed sensor stream contains (YAML), parsed and validated.

A scenario names the subjects whose recorded gestures are used, the sensor
clocks, the noise, the transitions (movement epenthesis) and the sequence of
static holds, dynamic gestures and idle pauses. See docs/streams.md for the
format. Every error names the file and the field at fault.
"""
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gesture_hri import channels
from gesture_hri.yaml_file import read_yaml

MAX_START_TIME_S = 2.0e9  # builtin_interfaces/Time.sec is int32: room for the stream after its start

N_STATIC_CLASSES = 24
N_DYNAMIC_CLASSES = 10

MAX_ITEMS = 20_000
"""Most entries a scenario's sequence may hold once its ``repeat:`` blocks are expanded."""
MAX_DURATION_S = 2 * 3600.0
"""Default limit of a composed stream's duration (a scenario may set another with ``max_duration_s``)."""

SCENARIO_DIR = Path(__file__).resolve().parents[2] / "params" / "scenarios"
_LABEL = re.compile(r"^(SG|DG)(\d+)$")


class ScenarioError(ValueError):
    """A scenario file or dictionary is invalid (message names the source and field)."""


@dataclass(frozen=True)
class ClockSpec:
    """A sensor clock: nominal rate, bounded timestamp jitter, constant offset from the glove clock."""

    rate_hz: float
    jitter_ms: float = 1.0
    clock_offset_ms: float = 0.0

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class NoiseSpec:
    """White measurement noise (standard deviations) added to every sensor sample."""

    glove_std: float = 1.0
    position_std_cm: float = 0.05
    angle_std_deg: float = 0.2


@dataclass(frozen=True)
class TremorSpec:
    """Low-frequency hand tremor (standard deviations) during holds and idle pauses."""

    glove_std: float = 0.0
    position_std_cm: float = 0.0
    angle_std_deg: float = 0.0
    cutoff_hz: float = 2.0


@dataclass(frozen=True)
class TransitionSpec:
    """Movement epenthesis between gestures: duration and random hand displacement ranges."""

    duration_s: tuple[float, float] = (0.4, 0.8)
    move_cm: tuple[float, float] = (0.0, 0.0)
    turn_deg: tuple[float, float] = (0.0, 0.0)
    home_pull: float = 0.5  # fraction of the way back to the start pose before the random move
    rest_after_dynamic_s: tuple[float, float] = (0.0, 0.0)  # the hand at rest after a dynamic gesture


@dataclass(frozen=True)
class Item:
    """One entry of the flattened sequence: a static hold, a dynamic gesture or an idle pause."""

    kind: str  # "static", "dynamic" or "idle"
    label: str  # "SG5", "DG3"; "" for idle
    duration_s: tuple[float, float]  # hold / idle duration range; (0, 0) for dynamic
    subject: int | None  # explicit performer (static-data subject id), else drawn from `subjects`
    where: str  # "sequence[2].items[0]" for error messages


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build with :func:`load_scenario` or :meth:`Scenario.from_dict`."""

    name: str
    subjects: tuple[int, ...]
    items: tuple[Item, ...]
    seed: int = 0
    dg_subjects: tuple[int, ...] | None = None
    glove: ClockSpec = ClockSpec(channels.GLOVE_RATE_HZ)
    tracker: ClockSpec = ClockSpec(channels.TRACKER_RATE_HZ)
    transition: TransitionSpec = TransitionSpec()
    noise: NoiseSpec = NoiseSpec()
    tremor: TremorSpec = TremorSpec()
    start_position_cm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_yaw_deg: float = 0.0
    start_time_ns: int = 1_700_000_000 * 1_000_000_000
    quantize_glove: bool = True
    synthetic_seed: int = 1
    source: str = "<dict>"
    max_duration_s: float = MAX_DURATION_S
    gesture_labels: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "gesture_labels", tuple(i.label for i in self.items if i.kind != "idle"))

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> "Scenario":
        """Validate a scenario mapping (as read from YAML); raises :class:`ScenarioError`."""
        return _Parser(source).scenario(data)

    def describe(self) -> str:
        """One line: name, number of items, subjects."""
        n_static = sum(i.kind == "static" for i in self.items)
        n_dynamic = sum(i.kind == "dynamic" for i in self.items)
        return (f"scenario {self.name!r} ({self.source}): {n_static} static holds, "
                f"{n_dynamic} dynamic gestures, subjects {list(self.subjects)}")


def scenario_path(name_or_path) -> Path:
    """Path of a scenario given as a file path or as a name in params/scenarios/ (with or without .yaml)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    for directory in _scenario_dirs():
        for candidate in (directory / f"{name_or_path}.yaml", directory / str(name_or_path)):
            if candidate.is_file():
                return candidate
    known = ", ".join(available_scenarios()) or "none"
    raise ScenarioError(f"{name_or_path}: no such scenario file or name (known names: {known})")


def available_scenarios() -> list[str]:
    """Names of the scenarios shipped in params/scenarios/."""
    names = set()
    for directory in _scenario_dirs():
        names.update(p.stem for p in directory.glob("*.yaml"))
    return sorted(names)


def load_scenario(spec) -> Scenario:
    """A :class:`Scenario` from a file path, a shipped scenario name, a dict or a Scenario."""
    if isinstance(spec, Scenario):
        return spec
    if isinstance(spec, dict):
        return Scenario.from_dict(spec)
    path = scenario_path(spec)
    return Scenario.from_dict(read_yaml(path, ScenarioError, "scenario file"), source=str(path))


def _scenario_dirs() -> list[Path]:
    dirs = [SCENARIO_DIR, Path(sys.prefix) / "share" / "gesture_hri" / "params" / "scenarios"]
    return [d for d in dirs if d.is_dir()]


def longest_duration_s(items, transition: TransitionSpec) -> float:
    """Upper bound of a sequence's holds, idle pauses, transitions and rests (dynamic gestures not counted)."""
    gestures = [i for i in items if i.kind != "idle"]
    n_dynamic = sum(i.kind == "dynamic" for i in gestures)
    return (sum(i.duration_s[1] for i in items) + max(len(gestures) - 1, 0) * transition.duration_s[1]
            + n_dynamic * transition.rest_after_dynamic_s[1])


class _Parser:
    """Turns a scenario mapping into a :class:`Scenario`, naming the field of any error."""

    TOP_KEYS = {"name", "subjects", "dg_subjects", "seed", "glove", "tracker", "transition", "noise",
                "tremor", "start", "sequence", "hold_s", "quantize_glove", "synthetic_seed", "max_duration_s"}

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, what: str):
        raise ScenarioError(f"{self.source}: {where}: {what}")

    def mapping(self, value, where: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
        if not isinstance(value, dict):
            self.fail(where, f"expected a mapping, got {type(value).__name__}")
        unknown = set(value) - allowed
        if unknown:
            self.fail(where, f"unknown key(s) {sorted(unknown)} (allowed: {sorted(allowed)})")
        missing = required - set(value)
        if missing:
            self.fail(where, f"missing key(s) {sorted(missing)}")
        return value

    def number(self, value, where: str, minimum: float = 0.0, strict: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            self.fail(where, f"expected a number, got {value!r}")
        if value < minimum or (strict and value == minimum):
            self.fail(where, f"must be {'>' if strict else '>='} {minimum}, got {value}")
        return float(value)

    def integer(self, value, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(where, f"expected an integer, got {value!r}")
        return int(value)

    def range_(self, value, where: str, minimum: float = 0.0) -> tuple[float, float]:
        """A duration-like value: a number, or [low, high] with low <= high."""
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                self.fail(where, f"expected a number or [low, high], got {value!r}")
            low = self.number(value[0], f"{where}[0]", minimum)
            high = self.number(value[1], f"{where}[1]", minimum)
            if low > high:
                self.fail(where, f"low {low} > high {high}")
            return low, high
        v = self.number(value, where, minimum)
        return v, v

    def subject_list(self, value, where: str) -> tuple[int, ...]:
        if not isinstance(value, (list, tuple)) or not value:
            self.fail(where, f"expected a non-empty list of subject ids, got {value!r}")
        return tuple(self.integer(v, f"{where}[{k}]") for k, v in enumerate(value))

    def clock(self, value, where: str, default_rate: float) -> ClockSpec:
        value = self.mapping(value, where, {"rate_hz", "jitter_ms", "clock_offset_ms"})
        rate = self.number(value.get("rate_hz", default_rate), f"{where}.rate_hz", 0.0, strict=True)
        jitter = self.number(value.get("jitter_ms", 1.0), f"{where}.jitter_ms")
        offset = value.get("clock_offset_ms", 0.0)
        offset = self.number(offset, f"{where}.clock_offset_ms", minimum=-np.inf)
        if jitter >= 500.0 / rate:
            self.fail(f"{where}.jitter_ms", f"{jitter} ms must be below half the period ({500.0 / rate:.3f} ms)")
        return ClockSpec(rate, jitter, offset)

    def scenario(self, data) -> Scenario:
        data = self.mapping(data, "scenario", self.TOP_KEYS, {"name", "subjects", "sequence"})
        name = data["name"]
        if not isinstance(name, str) or not name:
            self.fail("name", f"expected a non-empty string, got {name!r}")
        subjects = self.subject_list(data["subjects"], "subjects")
        dg_subjects = None
        if data.get("dg_subjects") is not None:
            dg_subjects = self.subject_list(data["dg_subjects"], "dg_subjects")
            if len(dg_subjects) != len(subjects):
                self.fail("dg_subjects", f"needs one entry per subject ({len(subjects)}), got {len(dg_subjects)}")
        seed = self.integer(data.get("seed", 0), "seed")
        glove = self.clock(data.get("glove", {}), "glove", channels.GLOVE_RATE_HZ)
        tracker = self.clock(data.get("tracker", {}), "tracker", channels.TRACKER_RATE_HZ)
        tr = self.mapping(data.get("transition", {}), "transition",
                          {"duration_s", "move_cm", "turn_deg", "home_pull", "rest_after_dynamic_s"})
        transition = TransitionSpec(
            self.range_(tr.get("duration_s", (0.4, 0.8)), "transition.duration_s"),
            self.range_(tr.get("move_cm", 0.0), "transition.move_cm"),
            self.range_(tr.get("turn_deg", 0.0), "transition.turn_deg"),
            self.number(tr.get("home_pull", TransitionSpec.home_pull), "transition.home_pull"),
            self.range_(tr.get("rest_after_dynamic_s", 0.0), "transition.rest_after_dynamic_s"),
        )
        if transition.home_pull > 1.0:
            self.fail("transition.home_pull", f"must be within [0, 1], got {transition.home_pull}")
        nz = self.mapping(data.get("noise", {}), "noise", {"glove_std", "position_std_cm", "angle_std_deg"})
        noise = NoiseSpec(*(self.number(nz.get(k, getattr(NoiseSpec, k)), f"noise.{k}")
                            for k in ("glove_std", "position_std_cm", "angle_std_deg")))
        tm = self.mapping(data.get("tremor", {}), "tremor",
                          {"glove_std", "position_std_cm", "angle_std_deg", "cutoff_hz"})
        tremor = TremorSpec(
            *(self.number(tm.get(k, getattr(TremorSpec, k)), f"tremor.{k}")
              for k in ("glove_std", "position_std_cm", "angle_std_deg")),
            self.number(tm.get("cutoff_hz", TremorSpec.cutoff_hz), "tremor.cutoff_hz", 0.0, strict=True),
        )
        if tremor.cutoff_hz >= glove.rate_hz / 2:
            self.fail("tremor.cutoff_hz", f"must be below half the glove rate ({glove.rate_hz / 2} Hz)")
        start = self.mapping(data.get("start", {}), "start", {"position_cm", "yaw_deg", "time_s"})
        position = start.get("position_cm", [0.0, 0.0, 0.0])
        if not isinstance(position, (list, tuple)) or len(position) != 3:
            self.fail("start.position_cm", f"expected [x, y, z], got {position!r}")
        position = tuple(self.number(v, f"start.position_cm[{k}]", -np.inf) for k, v in enumerate(position))
        yaw = self.number(start.get("yaw_deg", 0.0), "start.yaw_deg", -np.inf)
        start_time_s = self.number(start.get("time_s", 1_700_000_000), "start.time_s")
        if start_time_s > MAX_START_TIME_S:
            self.fail("start.time_s", f"must be <= {MAX_START_TIME_S:.0f} (a stamp's seconds are a 32-bit integer "
                                      f"in ROS messages), got {start_time_s}")
        start_time_ns = int(round(start_time_s * 1e9))
        quantize = data.get("quantize_glove", True)
        if not isinstance(quantize, bool):
            self.fail("quantize_glove", f"expected true or false, got {quantize!r}")
        synthetic_seed = self.integer(data.get("synthetic_seed", 1), "synthetic_seed")
        default_hold = self.range_(data["hold_s"], "hold_s") if "hold_s" in data else None
        rng = np.random.default_rng(seed)
        items = tuple(self.sequence(data["sequence"], "sequence", default_hold, set(subjects), rng))
        if not any(i.kind != "idle" for i in items):
            self.fail("sequence", "holds no static or dynamic gesture")
        max_duration = self.number(data.get("max_duration_s", MAX_DURATION_S), "max_duration_s", 0.0, strict=True)
        longest = longest_duration_s(items, transition)
        if longest > max_duration:
            self.fail("sequence", f"its holds, idle pauses and transitions alone can last {longest:.0f} s, above "
                                  f"the limit of {max_duration:.0f} s (max_duration_s)")
        return Scenario(name, subjects, items, seed, dg_subjects, glove, tracker, transition, noise, tremor,
                        position, yaw, start_time_ns, quantize, synthetic_seed, self.source, max_duration)

    def sequence(self, value, where: str, default_hold, subjects: set[int], rng) -> list[Item]:
        if not isinstance(value, list) or not value:
            self.fail(where, f"expected a non-empty list of items, got {value!r}")
        items = []
        for k, entry in enumerate(value):
            items.extend(self.item(entry, f"{where}[{k}]", default_hold, subjects, rng))
            if len(items) > MAX_ITEMS:
                self.fail(where, f"more than {MAX_ITEMS} items once repeats are expanded (at {where}[{k}])")
        return items

    def item(self, entry, where: str, default_hold, subjects: set[int], rng) -> list[Item]:
        if not isinstance(entry, dict):
            self.fail(where, f"expected a mapping like {{static: SG1, hold_s: 1.5}}, got {entry!r}")
        kinds = [k for k in ("static", "dynamic", "idle", "repeat") if k in entry]
        if len(kinds) != 1:
            self.fail(where, f"needs exactly one of static, dynamic, idle, repeat; got keys {sorted(entry)}")
        kind = kinds[0]
        if kind == "repeat":
            entry = self.mapping(entry, where, {"repeat", "items", "shuffle"}, {"items"})
            count = self.integer(entry["repeat"], f"{where}.repeat")
            if count < 1:
                self.fail(f"{where}.repeat", f"must be >= 1, got {count}")
            shuffle = entry.get("shuffle", False)
            if not isinstance(shuffle, bool):
                self.fail(f"{where}.shuffle", f"expected true or false, got {shuffle!r}")
            block = self.sequence(entry["items"], f"{where}.items", default_hold, subjects, rng)
            if count * len(block) > MAX_ITEMS:
                self.fail(f"{where}.repeat", f"{count} x {len(block)} items is more than the limit of {MAX_ITEMS}")
            out = []
            for _ in range(count):
                out.extend(block[i] for i in (rng.permutation(len(block)) if shuffle else range(len(block))))
            return out
        if kind == "idle":
            entry = self.mapping(entry, where, {"idle"})
            return [Item("idle", "", self.range_(entry["idle"], f"{where}.idle"), None, where)]
        allowed = {kind, "subject"} | ({"hold_s"} if kind == "static" else set())
        entry = self.mapping(entry, where, allowed)
        label = self.label(entry[kind], f"{where}.{kind}", "SG" if kind == "static" else "DG")
        subject = None
        if "subject" in entry:
            subject = self.integer(entry["subject"], f"{where}.subject")
            if subject not in subjects:
                self.fail(f"{where}.subject", f"{subject} is not one of the scenario's subjects {sorted(subjects)}")
        duration = (0.0, 0.0)
        if kind == "static":
            if "hold_s" in entry:
                duration = self.range_(entry["hold_s"], f"{where}.hold_s")
            elif default_hold is not None:
                duration = default_hold
            else:
                self.fail(where, "missing key hold_s (and no top-level hold_s default)")
            if duration[1] <= 0:
                self.fail(f"{where}.hold_s", "a static hold needs a positive duration")
        return [Item(kind, label, duration, subject, where)]

    def label(self, value, where: str, prefix: str) -> str:
        n_classes = N_STATIC_CLASSES if prefix == "SG" else N_DYNAMIC_CLASSES
        match = _LABEL.match(str(value))
        if not match or match.group(1) != prefix or not 1 <= int(match.group(2)) <= n_classes:
            self.fail(where, f"unknown gesture label {value!r} (expected {prefix}1..{prefix}{n_classes})")
        return f"{prefix}{int(match.group(2))}"
