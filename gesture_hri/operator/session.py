"""One operator session: the task script, the person's hand signal and policy, and the perfect recogniser.

Plain Python (the node is a thin adapter around it). ``perfect`` recognition (ground-truth
decisions, for tests and the benchmark's floor) decides each performed gesture at the time the
real graph would - a static hold ``PERFECT_STATIC_DELAY_S`` after it starts, a dynamic gesture
at its end - unless a fault for that gesture number says ``miss`` or another label.
"""
from __future__ import annotations

from dataclasses import dataclass

from gesture_hri.operator.hand import LiveHand
from gesture_hri.operator.policy import Action, Observation, OperatorPolicy
from gesture_hri.operator.task import load_task

PERFECT_STATIC_DELAY_S = 0.3
"""s from the start of a static hold to its decision (the segmentation's still frames, about 0.3 s)."""


@dataclass(frozen=True)
class Decision:
    t: float  # s since the session's start: the triggering frame
    label: str
    kind: str


def parse_faults(items) -> dict:
    """``["3:miss", "5:SG3"]`` -> ``{3: "miss", 5: "SG3"}`` (gesture numbers from 1)."""
    faults = {}
    for item in items:
        number, sep, what = str(item).partition(":")
        if not (sep and number.isdigit() and int(number) >= 1 and what):
            raise ValueError(f"fault {item!r}: expected N:miss or N:LABEL (N = gesture number from 1)")
        faults[int(number)] = what
    return faults


def operator_scenario(task, seed: int, subject: int | None = None, dg_subject: int | None = None) -> dict:
    """The stream scenario of ``task`` performed by the operator alone, seeded with ``seed``."""
    from gesture_hri.online.offline import scenario_variant

    op = task.operator
    subject = op.subject if subject is None else subject
    dg_subject = op.dg_subject if dg_subject is None else dg_subject
    overrides = {"seed": int(seed)}
    if subject is not None:
        overrides["subjects"] = [int(subject)]
        overrides["dg_subjects"] = None if dg_subject is None else [int(dg_subject)]
    return scenario_variant(task.stream, **overrides)


class OperatorSession:
    """Hand + policy (+ perfect decisions) of one run; times are seconds since the session's start."""

    def __init__(self, task, seed: int = 0, *, subject=None, dg_subject=None, data_dir=None, perfect=False,
                 faults=(), static_set=None, dynamic_set=None):
        from gesture_hri.stream.compose import load_gesture_data

        self.task = load_task(task)
        scenario = operator_scenario(self.task, seed, subject, dg_subject)
        if static_set is None or dynamic_set is None:
            static_set, dynamic_set, _ = load_gesture_data(data_dir, scenario.get("synthetic_seed", 1))
        hold = scenario.get("hold_s", [1.2, 1.4])
        hold = (hold, hold) if isinstance(hold, (int, float)) else tuple(hold)
        self.hand = LiveHand(scenario, static_set, dynamic_set, hold_s=hold,
                             rest_shape=self.task.operator.rest_shape)
        self.policy = OperatorPolicy(self.task, seed)
        self.perfect = perfect
        self.faults = parse_faults(faults)
        self._due: list[tuple[float, int, str, str]] = []
        self._events_sent = 0

    @property
    def subject(self) -> int:
        return self.hand.subject

    def step(self, obs: Observation) -> Action | None:
        """Let the operator look at ``obs`` and start the gesture it chooses (if any)."""
        action = self.policy.step(obs)
        if self.policy.release_at is not None:
            self.hand.cut(self.policy.release_at)
            self.policy.release_at = None
        if action is not None:
            performed = self.hand.perform(action.label, action.kind, obs.t)
            self.policy.started(action, performed.start_s, performed.end_s, performed.free_s)
            if self.perfect:
                self._plan_decision(performed)
        return action

    def _plan_decision(self, performed) -> None:
        fault = self.faults.get(performed.index + 1)
        if fault == "miss":
            return
        label = fault or performed.label
        kind = "dynamic" if label.startswith("DG") else "static"
        due = performed.end_s if performed.kind == "dynamic" else performed.start_s + PERFECT_STATIC_DELAY_S
        self._due.append((due, performed.index, label, kind))

    def decisions_until(self, t: float) -> list[Decision]:
        """Perfect decisions due by ``t``; a gesture cut short before its decision time gets none."""
        out, keep = [], []
        for due, index, label, kind in self._due:
            if due > t:
                keep.append((due, index, label, kind))
            elif self.hand.performed[index].end_s >= due - 1e-6:
                out.append(Decision(due, label, kind))
        self._due = keep
        return out

    def new_events(self) -> list[dict]:
        events = self.policy.events[self._events_sent:]
        self._events_sent = len(self.policy.events)
        return events
