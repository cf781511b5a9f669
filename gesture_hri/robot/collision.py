"""Collision awareness of the jog controller: proximity scaling and the contact stop (pure, no ROS).

Proximity scaling (MoveIt Servo's ``check_collisions``, with direction): the simulation measures,
every ``1 / collision_check_rate`` s, the closest points between each robot link and each scene
body (table, objects, intrusions) and between non-adjacent robot links (:class:`Proximity`).
Each pair gives a row ``g`` with ``d_dot = g . qdot`` (the rate of change of its distance, from
the link Jacobians at the closest points). A joint velocity that reduces a distance ``d`` is
scaled down uniformly (the direction is kept) so that the approach speed stays below the
allowed speed of ``collision_scaling_law``:

- ``braking`` (default): sqrt(2 a (d - stop)), a = ``collision_deceleration``: the speed from
  which a constant deceleration stops at the stop distance (a time-optimal, finite-time halt);
- ``linear`` x, ``smoothstep`` 3x^2 - 2x^3 or ``exponential`` (1000^x - 1) / 999 (MoveIt Servo's
  shape), times ``max_linear_speed``, x = (d - stop) / (threshold - stop) clipped to [0, 1]
  (these approach the stop distance asymptotically);

and so that one period never closes more than ``d - stop``: zero at the stop distance (within
``HOLD_BAND``, 0.1 mm, for any approach faster than ``CREEP_SPEED``: HALT_FOR_COLLISION), slowed otherwise (DECELERATE_FOR_COLLISION). Motion
that keeps or increases every distance is never scaled (the way out). Between two checks the
distances are predicted to first order (``d += g . qdot dt``).

Intrusions (an obstacle put or moved inside the threshold, e.g. a person's hand, rather than
approached by the arm): the arm does not drive on to the stop distance; it brakes at
``collision_deceleration`` from where it is and halts there (see :class:`ProximityScaler`), and
may approach that obstacle again only after leaving its threshold.

Contact stop (a cobot's collision detection): when the simulation reports a normal force above
``contact_force_threshold`` between the robot and anything but the grasped object,
:class:`ContactStop` latches: the arm is held still from that control period on (CONTACT_STOP)
until it is released deliberately (:meth:`CollisionGuard.release_contact_stop`: the servo's
``release_contact_stop`` service, which the task manager calls on the stop gesture), or a command
arrives whose motion moves away from every contact that tripped it (its point leaves within 60
degrees of the contact normal; a slide along the surface is not away). A zero twist does not
release it (the task manager sends those by itself whenever a motion ends), and neither does
turning ``check_collisions`` off.
"""
import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gesture_hri.field_types import check_field_types
from gesture_hri.robot.status import ServoCode

SCALING_LAWS = ("braking", "linear", "smoothstep", "exponential")
_EXP_BASE = 1000.0  # exponential law: 1/1000 of the full speed at x = 0+, as MoveIt Servo's 0.001
# a pair this close to its stop distance is at it (m): each new check measures a halted arm's
# distances slightly differently (pybullet's closest points, ~1e-7 m), and without the band the
# arm would creep by that much after each check instead of holding still
HOLD_BAND = 1e-4
# slower closing than this (m/s) at the stop distance is the numerical closing of a motion along a
# surface (a jog along the table): it is allowed the room left, so that the arm slides instead of sticking
CREEP_SPEED = 1e-4


@dataclass
class CollisionParameters:
    """Proximity and contact settings (m, N, Hz); names as MoveIt Servo's where it has one."""

    check_collisions: bool = True
    collision_check_rate: float = 100.0
    scene_collision_proximity_threshold: float = 0.05
    self_collision_proximity_threshold: float = 0.03
    scene_collision_stop_distance: float = 0.01
    self_collision_stop_distance: float = 0.005
    collision_scaling_law: str = "braking"
    collision_deceleration: float = 5.0
    contact_force_threshold: float = 20.0
    grasp_zone: float = 0.06

    def __post_init__(self):
        check_field_types(self, "collision parameter ")
        if self.collision_scaling_law not in SCALING_LAWS:
            raise ValueError(f"collision_scaling_law must be one of {SCALING_LAWS}, got {self.collision_scaling_law!r}")
        for kind in ("scene", "self"):
            stop = getattr(self, f"{kind}_collision_stop_distance")
            threshold = getattr(self, f"{kind}_collision_proximity_threshold")
            if not 0 <= stop < threshold:
                raise ValueError(f"need 0 <= {kind}_collision_stop_distance ({stop}) < "
                                 f"{kind}_collision_proximity_threshold ({threshold})")
        for name in ("collision_check_rate", "contact_force_threshold", "collision_deceleration"):
            if not getattr(self, name) > 0:
                raise ValueError(f"collision parameter {name} must be > 0, got {getattr(self, name)}")
        if not self.grasp_zone >= 0:
            raise ValueError(f"grasp_zone must be >= 0, got {self.grasp_zone}")

    def band(self, kind: str) -> tuple:
        """``(stop distance, proximity threshold)`` of ``"scene"``, ``"self"`` or ``"grasp"`` pairs
        (the tool point halts at the grasp point's height: the fingers reach it, not through the object)."""
        if kind == "grasp":
            return 0.0, max(self.grasp_zone, 1e-6)
        return getattr(self, f"{kind}_collision_stop_distance"), getattr(self, f"{kind}_collision_proximity_threshold")

    @property
    def query_distance(self) -> float:
        """Pairs farther apart than this cannot limit the motion: the simulation need not report them."""
        return max(self.scene_collision_proximity_threshold, self.self_collision_proximity_threshold)


def braking_speed(room, deceleration: float, speed_limit: float) -> np.ndarray:
    """The speed from which ``deceleration`` stops within ``room`` (m), at most ``speed_limit``."""
    return np.minimum(speed_limit, np.sqrt(2.0 * deceleration * np.maximum(room, 0.0)))


def allowed_speed(distances, stops, thresholds, params: CollisionParameters, speed_limit: float) -> np.ndarray:
    """Approach speed (m/s) allowed at each distance (see the module docstring)."""
    room = np.maximum(np.asarray(distances, float) - stops, 0.0)
    if params.collision_scaling_law == "braking":
        return braking_speed(room, params.collision_deceleration, speed_limit)
    return speed_limit * scaling_law(room / (thresholds - stops), params.collision_scaling_law)


def scaling_law(x, law: str = "linear"):
    """Fraction of the full speed allowed at normalised distance ``x`` (0 at the stop distance, 1 at the
    threshold) for the laws that have one (all but ``braking``)."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    if law == "linear":
        return x
    if law == "smoothstep":
        return x * x * (3.0 - 2.0 * x)
    if law == "exponential":
        return (np.power(_EXP_BASE, x) - 1.0) / (_EXP_BASE - 1.0)
    raise ValueError(f"unknown collision_scaling_law {law!r}; known: {SCALING_LAWS}")


@dataclass
class Proximity:
    """Closest points of one pair: a robot link (``link``, point ``point``) and an obstacle.

    ``other_link`` is the second robot link of a self pair (``other_point`` its point), None for a
    scene body (``obstacle`` names it). ``normal`` (unit) points from the obstacle to the link:
    moving the link along it increases ``distance`` (m, negative when penetrating).
    """

    link: str
    point: np.ndarray
    normal: np.ndarray
    distance: float
    obstacle: str = ""
    other_link: str | None = None
    other_point: np.ndarray | None = None
    grasp: bool = False  # the tool point against the grasp height of the object it reaches for

    @property
    def kind(self) -> str:
        return "grasp" if self.grasp else "scene" if self.other_link is None else "self"


class ProximityRows:
    """``d_dot = G qdot`` for a set of pairs, from Pinocchio Jacobians at the closest points."""

    def __init__(self, model, frame_of_link: dict):
        self.model = model
        self.frame_of_link = frame_of_link  # link name -> pinocchio frame id
        self.data = model.model.createData()

    def _point_jacobian(self, link: str, point: np.ndarray) -> np.ndarray:
        frame = self.frame_of_link[link]
        jac = pin.getFrameJacobian(self.model.model, self.data, frame, pin.LOCAL_WORLD_ALIGNED)
        offset = np.asarray(point, float) - self.data.oMf[frame].translation
        return jac[:3] - pin.skew(offset) @ jac[3:]

    def point_jacobians(self, q, pairs: list) -> np.ndarray:
        """``v = J qdot`` of each pair's point on its link, relative to the other link's point for a
        self pair (len(pairs) x 3 x nq)."""
        out = np.zeros((len(pairs), 3, self.model.nq))
        if not pairs:
            return out
        pin.computeJointJacobians(self.model.model, self.data, np.asarray(q, float))
        pin.updateFramePlacements(self.model.model, self.data)
        for i, pair in enumerate(pairs):
            out[i] = self._point_jacobian(pair.link, pair.point)
            if pair.other_link is not None:
                out[i] -= self._point_jacobian(pair.other_link, pair.other_point)
        return out

    def rows(self, q, pairs: list) -> np.ndarray:
        """One row per pair (len(pairs) x nq): the rate of its distance per joint velocity."""
        return distance_rows(pairs, self.point_jacobians(q, pairs))

    def point_speeds(self, q, pairs: list, qdot) -> np.ndarray:
        """Speed (m/s) of each pair's point on its link (relative to the other link's point for a self pair)."""
        return np.linalg.norm(self.point_jacobians(q, pairs) @ np.asarray(qdot, float), axis=1)


def distance_rows(pairs: list, jacobians: np.ndarray) -> np.ndarray:
    """``d_dot = normal . (J qdot)`` of each pair as rows (len(pairs) x nq) from its point Jacobian."""
    return np.einsum("ij,ijk->ik", np.array([p.normal for p in pairs], float).reshape(-1, 3), jacobians)


class ProximityScaler:
    """The latest pairs and their rows; scales each period's joint velocity (see the module docstring).

    Intrusions: a scene pair inside its threshold at a check whose obstacle no pair of the
    last check had in the query margin (an obstacle put there, not one the arm approached), or
    that is more than ``INTRUSION_JUMP`` closer than predicted (it moved), makes its obstacle an
    intrusion: the stop distance of each of its pairs moves out to where the arm, braking at
    ``collision_deceleration`` from the pair's approach speed at the first command after it,
    comes to rest (a halt within v / a, <= 50 ms at the default limits), until no pair of that
    obstacle is inside the threshold any more.
    """

    INTRUSION_JUMP = 0.005  # m: closer than predicted by more than this: the obstacle moved

    def __init__(self, params: CollisionParameters):
        self.params = params
        self.clear()

    def clear(self) -> None:
        """Forget every pair (start-up, reset, checks off): the next check sees no intrusion."""
        self.pairs, self.rows = [], np.zeros((0, 0))
        self.distances = np.zeros(0)
        self.stops = self.thresholds = np.zeros(0)
        self.seen = None  # obstacles of the last check's pairs; None: no check since the last clear
        self.intrusions = {}  # intruding obstacle -> {pair key: its stop distance moved out}

    @staticmethod
    def key(pair) -> tuple:
        return pair.link, pair.obstacle, pair.other_link, pair.kind

    def update(self, pairs: list, rows: np.ndarray) -> None:
        """New measurement (pairs at the current q, their rows)."""
        predicted = dict(zip(map(self.key, self.pairs), self.distances))
        self.pairs, self.rows = list(pairs), np.asarray(rows, float)
        self.distances = np.array([p.distance for p in pairs], float)
        bands = np.array([self.params.band(p.kind) for p in pairs], float).reshape(-1, 2)
        self.stops, self.thresholds = bands[:, 0], bands[:, 1]
        keys = [self.key(p) for p in pairs]
        inside = [p.kind == "scene" and d < t for p, d, t in zip(pairs, self.distances, self.thresholds)]
        if self.seen is not None:
            for k, p, is_inside in zip(keys, pairs, inside):
                if is_inside and p.obstacle not in self.intrusions and (
                        p.obstacle not in self.seen or (k in predicted and p.distance < predicted[k] - self.INTRUSION_JUMP)):
                    self.intrusions[p.obstacle] = {}
        near = {p.obstacle for p, is_inside in zip(pairs, inside) if is_inside}
        self.intrusions = {name: stops for name, stops in self.intrusions.items() if name in near}
        self.seen = {p.obstacle for p in pairs}

    def forget(self, obstacle: str) -> None:
        """``obstacle`` was put (or put again) into the scene: its next pairs inside the threshold intrude."""
        if self.seen is not None:
            self.seen.discard(obstacle)
        self.intrusions.pop(obstacle, None)

    def _intrusion_stops(self, approach: np.ndarray) -> np.ndarray:
        """The stop distance of each pair, moved out for the pairs of an intruding obstacle (each pair's
        fixed at the first command after the intrusion, or after the pair came within the threshold)."""
        stops = self.stops.copy()
        if not self.intrusions:
            return stops
        a = self.params.collision_deceleration
        for i, pair in enumerate(self.pairs):
            moved = self.intrusions.get(pair.obstacle) if pair.kind == "scene" else None
            if moved is None:
                continue
            k = self.key(pair)
            if k not in moved:  # (less the hold band: a motion along it is not held at once)
                v = max(float(approach[i]), 0.0)
                moved[k] = float(self.distances[i]) - v * v / (2.0 * a) - HOLD_BAND
            stops[i] = max(moved[k], float(self.stops[i]))  # never inside the stop distance
        return stops

    @property
    def min_distance(self) -> float:
        return float(self.distances.min()) if self.distances.size else math.inf

    def scale(self, qdot: np.ndarray, dt: float, speed_limit: float) -> tuple:
        """``(scale in [0, 1], index of the limiting pair or -1)`` for the joint velocity ``qdot``."""
        if not self.pairs or not np.any(qdot):
            return 1.0, -1
        approach = -(self.rows @ qdot)  # m/s, > 0: closing
        closing = approach > 1e-9
        if not closing.any():
            return 1.0, -1
        stops = self._intrusion_stops(approach)
        allowed = allowed_speed(self.distances, stops, self.thresholds, self.params, speed_limit)
        room = self.distances - stops
        if self.intrusions:  # braking to the moved stop whatever the law (the linear laws would jump to zero)
            allowed = np.where(stops > self.stops, braking_speed(room, self.params.collision_deceleration,
                                                                 speed_limit), allowed)
        held = (room <= HOLD_BAND) & (approach > CREEP_SPEED)  # at the stop distance, approached
        allowed = np.minimum(allowed, np.where(held, 0.0, np.maximum(room, 0.0)) / dt)
        ratios = np.where(closing, allowed / np.where(closing, approach, 1.0), np.inf)
        index = int(np.argmin(ratios))
        return (float(min(1.0, ratios[index])), index) if ratios[index] < 1.0 else (1.0, -1)

    def advance(self, qdot: np.ndarray, dt: float) -> None:
        """First-order prediction of the distances after a period with ``qdot``."""
        if self.pairs:
            self.distances = self.distances + (self.rows @ qdot) * dt


class ContactStop:
    """Latched stop on a contact force above the threshold (see the module docstring).

    A release acknowledges the force of that moment: a contact that persists after it trips the
    stop again only when its force doubles, or once it has dropped below the threshold first
    (pushing further in is the proximity scaling's to stop: the distance is below the stop distance).
    """

    # motion away from a contact: its point leaves along the contact normal, within 60 degrees of it
    # (a slide along the surface is not away: the measured normal of a face contact tilts by a few
    # degrees, so a jog along the face has a small rate of either sign)
    AWAY_COSINE = 0.5

    def __init__(self):
        self.active = False
        self.contacts = []  # Proximity of each contact (normal from the other body to the robot link)
        self.jacobians = np.zeros((0, 3, 0))  # point Jacobian of each contact
        self.force = 0.0
        self.acknowledged = 0.0
        self.trips = 0

    @property
    def rows(self) -> np.ndarray:
        """Distance rate per joint velocity of each tripping contact."""
        return distance_rows(self.contacts, self.jacobians)

    def observe(self, contacts: list, jacobians: np.ndarray, force: float, threshold: float) -> bool:
        """The contacts after a physics step, their point Jacobians and their largest normal force;
        True when this trips the stop."""
        if force <= threshold:
            self.acknowledged = 0.0
            return False
        if not self.active and self.acknowledged and force <= 2.0 * self.acknowledged:
            return False
        tripped = not self.active
        self.active, self.contacts, self.jacobians, self.force = True, list(contacts), np.asarray(jacobians, float), \
            float(force)
        self.trips += tripped
        return tripped

    def release(self) -> None:
        if self.active:
            self.acknowledged = self.force
        self.active, self.contacts, self.jacobians, self.force = False, [], np.zeros((0, 3, 0)), 0.0

    def moves_away(self, qdot: np.ndarray) -> bool:
        """Whether ``qdot`` moves every tripping contact's point away from it: along its normal at
        at least ``AWAY_COSINE`` of the point's speed."""
        qdot = np.asarray(qdot, float)
        if not self.contacts or not np.any(qdot):
            return False
        rates = self.rows @ qdot
        speeds = np.linalg.norm(self.jacobians @ qdot, axis=1)
        return bool(np.all(rates > 1e-6) and np.all(rates >= self.AWAY_COSINE * speeds))

    def allows(self, qdot: np.ndarray) -> bool:
        """While latched: motion away from every tripping contact (:meth:`moves_away`) releases the
        latch and moves; anything else is held."""
        if not self.active:
            return True
        if self.moves_away(qdot):
            self.release()
            return True
        return False


class CollisionGuard:
    """Proximity scaling plus the contact stop for one arm and one world (e.g. :class:`BreakfastSim`).

    Per control period: :meth:`before_step` (measures the closest pairs when a check is due),
    the controller's step calls :meth:`limit` on its joint velocity, then the world steps and
    :meth:`after_step` reads the contact forces. ``world`` needs ``closest_pairs(scene_distance,
    self_distance, grasp_zone)``, ``contacts(grasp_zone)``, ``link_frames()`` and ``obstacle_ids()``.
    """

    # pairs farther than the threshold are still reported this much farther, so that a pair that
    # enters the threshold between two checks is already known
    QUERY_MARGIN = 0.02
    LINK_SPEED = 1.0  # m/s no link point exceeds at the jog speed limits: the margin covers one check period

    def __init__(self, model, world, params: CollisionParameters | None = None):
        self.world = world
        self.params = params or CollisionParameters()
        self.proximity_rows = ProximityRows(model, world.link_frames())
        self._obstacles = world.obstacle_ids()  # intrusions (name -> serial of its putting) at the last check
        self.scaler = ProximityScaler(self.params)
        self.contact_stop = ContactStop()
        self._next_check = -math.inf
        self.checks = 0
        self.check_seconds = self.last_check_seconds = 0.0
        self.max_force = 0.0
        self.limiting = None  # the pair that limited the last scaled step

    @property
    def params(self) -> CollisionParameters:
        return self._params

    @params.setter
    def params(self, params: CollisionParameters) -> None:
        self._params = params
        if hasattr(self, "scaler"):
            self.scaler.params = params
            self.check_now()  # thresholds changed
            self.scaler.seen = None  # pairs the new thresholds bring in are not intrusions
            if not params.check_collisions:
                self.scaler.clear()  # a latched contact stop holds: only a release or motion away ends it

    def before_step(self, q, now: float) -> None:
        """Measure the closest pairs at ``q`` when ``1 / collision_check_rate`` has passed since the last check."""
        p = self.params
        if not p.check_collisions or now < self._next_check:
            return
        self._next_check = now + 1.0 / p.collision_check_rate - 1e-9
        start = time.perf_counter()
        obstacles = self.world.obstacle_ids()
        for name in set(obstacles) | set(self._obstacles):
            if obstacles.get(name) != self._obstacles.get(name):
                self.scaler.forget(name)  # added, replaced or removed since the last check
        self._obstacles = obstacles
        margin = max(self.QUERY_MARGIN, self.LINK_SPEED / p.collision_check_rate)
        pairs = self.world.closest_pairs(p.scene_collision_proximity_threshold + margin,
                                         p.self_collision_proximity_threshold + margin, p.grasp_zone)
        self.scaler.update(pairs, self.proximity_rows.rows(q, pairs))
        self.last_check_seconds = time.perf_counter() - start
        self.check_seconds += self.last_check_seconds
        self.checks += 1

    def check_now(self) -> None:
        """The scene changed (an obstacle came or went): measure in the next control period."""
        self._next_check = -math.inf

    def reset(self) -> None:
        """The arm jumped (the simulation was reset): forget the distances and any contact stop, measure at once."""
        self.scaler.clear()
        self.contact_stop.release()
        self.contact_stop.acknowledged = 0.0
        self.check_now()

    def release_contact_stop(self) -> bool:
        """The deliberate release of a latched contact stop; False when none was latched."""
        latched = self.contact_stop.active
        self.contact_stop.release()
        return latched

    def limit(self, qdot, dt: float, speed_limit: float, flags: set) -> np.ndarray:
        """The joint velocity allowed this period; adds the collision status codes to ``flags``."""
        if not self.contact_stop.allows(qdot):
            flags.add(ServoCode.CONTACT_STOP)
            return np.zeros_like(qdot)
        if not self.params.check_collisions:
            return qdot
        scale, index = self.scaler.scale(qdot, dt, speed_limit)
        self.limiting = self.scaler.pairs[index] if index >= 0 else None
        if scale >= 1.0:
            return qdot
        flags.add(ServoCode.HALT_FOR_COLLISION if scale <= 1e-9 else ServoCode.DECELERATE_FOR_COLLISION)
        return qdot * scale if scale > 1e-9 else np.zeros_like(qdot)

    def advance(self, qdot, dt: float) -> None:
        """The step was taken: predict the distances to the next check."""
        self.scaler.advance(qdot, dt)

    def after_step(self, q) -> None:
        """Read the contact forces after the world's step; a force above the threshold trips the stop."""
        if not self.params.check_collisions:
            return
        contacts = self.world.contacts(self.params.grasp_zone)
        force = max((f for _, f in contacts), default=0.0)
        self.max_force = max(self.max_force, force)
        threshold = self.params.contact_force_threshold
        pairs = [c for c, f in contacts if f > threshold]
        self.contact_stop.observe(pairs, self.proximity_rows.point_jacobians(q, pairs), force, threshold)

    def describe(self) -> str:
        """What holds the arm, for the status message ("" when nothing)."""
        if self.contact_stop.active:
            c = self.contact_stop.contacts[0] if self.contact_stop.contacts else None
            where = f" between {c.link} and {c.obstacle}" if c else ""
            return (f"contact force {self.contact_stop.force:.1f} N{where} above contact_force_threshold "
                    f"{self.params.contact_force_threshold:g} N: release it (stop gesture) or move away")
        if self.limiting is not None:
            pair = self.limiting
            return f"{pair.link} at {pair.distance * 1000:.1f} mm from {pair.obstacle}"
        return ""

    def summary(self) -> str:
        """Counts for the log: checks, their mean cost, contact stops, largest contact force."""
        mean = self.check_seconds / self.checks * 1e3 if self.checks else 0.0
        return (f"collision checks: {self.checks} (mean {mean:.3f} ms), contact stops: {self.contact_stop.trips}, "
                f"largest contact force {self.max_force:.1f} N")
