"""Cartesian jog controller: a twist command in the base or tool frame -> next joint positions.

One :meth:`JogController.step` per control period does, in order (MoveIt Servo's pipeline,
with its parameter names where there is one):

1. validate the command (finite, known frame, magnitude below the reject thresholds, stamp
   not in the future) and check its age against ``incoming_command_timeout``; an invalid or
   stale command sets the target twist to zero (the robot halts smoothly);
2. clamp the speed to ``max_linear_speed`` / ``max_angular_speed`` and express the twist in
   the base frame (tool-frame commands are rotated by the current tool orientation);
3. keep the tool in the workspace box: the outward speed is ramped down over
   ``workspace_braking_distance`` and is zero at the wall;
4. damped least-squares differential IK (damping grows as the smallest singular value of
   the Jacobian falls below ``singular_value_threshold``), with a joint-centring term in
   the null space while moving;
5. singularity: moving toward a higher condition number above ``lower_singularity_threshold``
   scales the speed down linearly (to 10 % at least), and stops it at ``hard_stop_singularity_threshold``;
   motion that lowers the condition number is always allowed (the way out);
6. joint limits: a joint moving toward its limit is slowed over ``joint_braking_distance``
   and stops at ``joint_limit_margin``; a joint at its margin is then taken out of the IK and
   the other joints carry on when they can still track the command (the redundancy of a
   7-joint arm), else the motion halts; joint speeds never exceed the rated limits (the whole
   joint velocity is scaled, so the Cartesian direction is kept);
7. smoothing: the achieved twist moves toward the target with at most ``linear_acceleration``
   / ``angular_acceleration``, and never exceeds ``max_linear_speed`` / ``max_angular_speed``
   (a limit lowered at run time holds from the next period on, by an abrupt slow-down);
8. collisions (when a :class:`gesture_hri.robot.collision.CollisionGuard` is attached as
   ``guard``): the joint velocity is scaled so that no link closes on the scene or on another
   link faster than the proximity law allows (zero at the stop distance), and held at zero
   while a contact stop is latched (a zero-twist command or motion away from the contact
   releases it);
9. a final check on the integrated step (joint bounds, workspace box and the hard singularity
   threshold on the forward kinematics of the next configuration) rejects any step that would
   still violate one.

Everything is deterministic: the same states and commands give the same joint positions.
"""
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from gesture_hri.field_types import check_field_types
from gesture_hri.robot.model import RobotModel
from gesture_hri.robot.servo_interface import DEFAULT as SHARED
from gesture_hri.robot.servo_interface import ServoInterface
from gesture_hri.robot.status import ServoCode


@dataclass
class JogParameters:
    """Limits and gains of the jog controller (all SI units: m, rad, s)."""

    base_frame: str = SHARED.base_frame
    tool_frame: str = SHARED.tool_frame
    max_linear_speed: float = SHARED.max_linear_speed
    max_angular_speed: float = SHARED.max_angular_speed
    reject_linear_speed: float = 2.0
    reject_angular_speed: float = 6.0
    linear_acceleration: float = 5.0
    angular_acceleration: float = 20.0
    incoming_command_timeout: float = 0.1
    lower_singularity_threshold: float = 17.0
    hard_stop_singularity_threshold: float = 30.0
    singular_value_threshold: float = 0.05
    max_damping: float = 0.05
    joint_limit_margin: float = 0.05
    joint_braking_distance: float = 0.25
    workspace_min: tuple = (0.15, -0.7, 0.03)
    workspace_max: tuple = (0.9, 0.7, 1.1)
    workspace_braking_distance: float = 0.03
    nullspace_gain: float = 0.3

    def __post_init__(self):
        self.interface()  # frame names and the speed limits (> 0, finite)
        check_field_types(self, "jog parameter ")
        lo, hi = np.asarray(self.workspace_min, float), np.asarray(self.workspace_max, float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(lo < hi):
            raise ValueError(f"workspace_min {self.workspace_min} must be 3 values below workspace_max {self.workspace_max}")
        if not 0 < self.lower_singularity_threshold < self.hard_stop_singularity_threshold:
            raise ValueError("need 0 < lower_singularity_threshold < hard_stop_singularity_threshold")
        for name in ("linear_acceleration", "angular_acceleration", "incoming_command_timeout",
                     "singular_value_threshold", "joint_braking_distance", "workspace_braking_distance"):
            if not getattr(self, name) > 0:
                raise ValueError(f"jog parameter {name} must be > 0, got {getattr(self, name)}")
        for name in ("max_damping", "joint_limit_margin", "nullspace_gain"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"jog parameter {name} must be >= 0, got {getattr(self, name)}")
        if self.reject_linear_speed < self.max_linear_speed:
            raise ValueError(f"reject_linear_speed {self.reject_linear_speed} must be at least "
                             f"max_linear_speed {self.max_linear_speed}")
        if self.reject_angular_speed < self.max_angular_speed:
            raise ValueError(f"reject_angular_speed {self.reject_angular_speed} must be at least "
                             f"max_angular_speed {self.max_angular_speed}")

    def interface(self) -> ServoInterface:
        """The frame names and speed limits a command sender must respect."""
        return ServoInterface(self.base_frame, self.tool_frame, self.max_linear_speed, self.max_angular_speed)


@dataclass
class JogCommand:
    """A twist of the tool frame origin: linear (m/s) and angular (rad/s), in ``frame``, stamped (s)."""

    linear: np.ndarray
    angular: np.ndarray
    frame: str
    stamp: float


@dataclass
class JogStep:
    """Result of one control period."""

    q: np.ndarray
    qdot: np.ndarray
    twist: np.ndarray
    code: ServoCode
    message: str
    condition: float
    flags: set = field(default_factory=set)


_MIN_SINGULARITY_SCALE = 0.1
_MIN_BRAKING_SCALE = 0.05
_HALT_ORDER = (ServoCode.HALT_FOR_COLLISION, ServoCode.HALT_FOR_SINGULARITY, ServoCode.HALT_FOR_JOINT_LIMIT,
               ServoCode.HALT_FOR_WORKSPACE, ServoCode.DECELERATE_FOR_COLLISION, ServoCode.DECELERATE_FOR_SINGULARITY,
               ServoCode.DECELERATE_FOR_JOINT_LIMIT)
_COLLISION_CODES = (ServoCode.CONTACT_STOP, ServoCode.HALT_FOR_COLLISION, ServoCode.DECELERATE_FOR_COLLISION)


class CommandCheck(NamedTuple):
    """Verdict on a command: status code, message, and a fixed cause key ("" when usable)."""

    code: ServoCode
    message: str
    cause: str


def validate_command(command: JogCommand | None, params: JogParameters, now: float) -> CommandCheck:
    """NO_WARNING when usable, else STALE_COMMAND or INVALID_COMMAND, with the cause.

    Causes: ``no_command``, ``bad_shape``, ``not_finite``, ``unknown_frame``, ``too_fast``,
    ``future_stamp`` (more than ``incoming_command_timeout`` ahead of ``now``: invalid) and
    ``old_stamp`` (older than ``incoming_command_timeout``: stale).
    """
    if command is None:
        return CommandCheck(ServoCode.STALE_COMMAND, "no command received", "no_command")
    linear = np.asarray(command.linear, float)
    angular = np.asarray(command.angular, float)
    invalid = ServoCode.INVALID_COMMAND
    if linear.shape != (3,) or angular.shape != (3,):
        return CommandCheck(invalid, "twist must have 3 linear and 3 angular components", "bad_shape")
    if not (np.all(np.isfinite(linear)) and np.all(np.isfinite(angular)) and np.isfinite(command.stamp)):
        return CommandCheck(invalid, "twist or stamp is not finite (NaN/inf)", "not_finite")
    if command.frame not in (params.base_frame, params.tool_frame):
        return CommandCheck(invalid, f"unknown frame_id {command.frame!r} (expected {params.base_frame!r} "
                                     f"or {params.tool_frame!r})", "unknown_frame")
    if _norm(linear) > params.reject_linear_speed:
        return CommandCheck(invalid, f"linear speed {_norm(linear):.3g} m/s above reject_linear_speed "
                                     f"{params.reject_linear_speed}", "too_fast")
    if _norm(angular) > params.reject_angular_speed:
        return CommandCheck(invalid, f"angular speed {_norm(angular):.3g} rad/s above reject_angular_speed "
                                     f"{params.reject_angular_speed}", "too_fast")
    age = now - command.stamp
    if age < -params.incoming_command_timeout:
        return CommandCheck(invalid, f"stamp {-age:.3f} s in the future", "future_stamp")
    if age > params.incoming_command_timeout:
        return CommandCheck(ServoCode.STALE_COMMAND, f"command {age:.3f} s old "
                            f"(incoming_command_timeout {params.incoming_command_timeout})", "old_stamp")
    return CommandCheck(ServoCode.NO_WARNING, "", "")


def _norm(vector: np.ndarray) -> float:
    return math.sqrt(float(vector @ vector))


def _clamp_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    norm = _norm(vector)
    return vector * (limit / norm) if norm > limit else vector


class JogController:
    """Stateful jog controller of one arm: holds q and the achieved twist (for smoothing)."""

    def __init__(self, model: RobotModel, params: JogParameters | None = None, q0=None):
        self.model = model
        self.params = params or JogParameters()  # the setter also sets the workspace box
        q0 = model.home if q0 is None else np.asarray(q0, float)
        if q0.shape != (model.nq,):
            raise ValueError(f"initial q has {q0.size} values, the model has {model.nq} joints")
        if np.any(q0 < model.lower) or np.any(q0 > model.upper):
            raise ValueError(f"initial q {q0} outside the joint limits")
        self.q = q0.copy()
        self.twist = np.zeros(6)
        self.lower, self.upper = model.lower, model.upper
        self.vmax = model.max_velocity
        self.mid = 0.5 * (self.lower + self.upper)
        self.half_range = 0.5 * (self.upper - self.lower)
        self._singularity_halted = False
        self._pose, self._jac = model.tool_jacobian(self.q)
        self._condition_now = None  # condition number at q (computed when needed)
        self._dt = 1.0
        self.guard = None  # a CollisionGuard, or None: no collision checks
        self.holding = True  # the last step was asked for no motion of a still arm

    @property
    def params(self) -> JogParameters:
        """Limits and gains; a new value (validated by JogParameters) applies from the next :meth:`step`."""
        return self._params

    @params.setter
    def params(self, params: JogParameters) -> None:
        self._params = params
        self.ws_lo = np.asarray(params.workspace_min, float)
        self.ws_hi = np.asarray(params.workspace_max, float)

    @property
    def tool_pose(self):
        """Tool pose (pinocchio SE3, base frame) at the current q."""
        return self._pose

    def reset(self, q) -> None:
        """Jump to ``q`` at rest (e.g. after the simulation was reset)."""
        self.q = np.asarray(q, float).copy()
        self.twist = np.zeros(6)
        self._singularity_halted = False
        self._pose, self._jac = self.model.tool_jacobian(self.q)
        self._condition_now = None
        if self.guard is not None:
            self.guard.reset()

    # -- pipeline stages -------------------------------------------------------------
    def _target_twist(self, command, now):
        code, message, _ = validate_command(command, self.params, now)
        if code != ServoCode.NO_WARNING:
            return np.zeros(6), code, message
        linear = _clamp_norm(np.asarray(command.linear, float), self.params.max_linear_speed)
        angular = _clamp_norm(np.asarray(command.angular, float), self.params.max_angular_speed)
        if command.frame == self.params.tool_frame:
            rotation = self._pose.rotation
            linear, angular = rotation @ linear, rotation @ angular
        return np.concatenate([linear, angular]), ServoCode.NO_WARNING, ""

    def _workspace_clip(self, twist, flags):
        """Limit each outward linear component by the distance to its wall (zero at or beyond it)."""
        p = self._pose.translation
        v = twist[:3]
        room = np.where(v > 0, self.ws_hi - p, p - self.ws_lo)
        allowed = np.where(room > 0, self.params.max_linear_speed * np.clip(
            room / self.params.workspace_braking_distance, _MIN_BRAKING_SCALE, 1.0), 0.0)
        allowed = np.minimum(allowed, np.maximum(room, 0.0) / self._dt)
        speed = np.abs(v)
        if not (speed > allowed + 1e-12).any():
            return twist
        flags.add(ServoCode.HALT_FOR_WORKSPACE)
        clipped = twist.copy()
        clipped[:3] = np.copysign(np.minimum(speed, allowed), v)
        return clipped

    def _inverse(self, jac, free=None):
        """DLS inverse (n x 6), null-space projector and condition number of ``jac``.

        ``free`` (bool mask) restricts the solution to those joints; the others get zero velocity.
        """
        n = self.model.nq
        columns = jac if free is None else jac[:, free]
        u, s, vt = np.linalg.svd(columns)
        eps, lam_max = self.params.singular_value_threshold, self.params.max_damping
        k = min(6, columns.shape[1])
        s = s[:k]
        lam2 = np.where(s < eps, (1.0 - (s / eps) ** 2) * lam_max ** 2, 0.0)
        inverse = (vt[:k].T * (s / (s ** 2 + lam2))) @ u[:, :k].T
        null = vt[k:].T @ vt[k:] if vt.shape[0] > k else np.zeros((columns.shape[1], columns.shape[1]))
        condition = s[0] / max(s[-1], 1e-12) if k == 6 else np.inf
        if free is None:
            return inverse, null, condition
        full_inverse, full_null = np.zeros((n, 6)), np.zeros((n, n))
        full_inverse[free] = inverse
        full_null[np.ix_(free, free)] = null
        return full_inverse, full_null, condition

    def _lock_saturated(self, inverse, null, target, qdot, flags):
        """Take joints at their margin (moving toward the limit) out of the IK; halt if the rest cannot track."""
        free = np.ones(self.model.nq, bool)
        for _ in range(self.model.nq):
            to_limit = np.where(qdot > 0, self.upper - self.q, self.q - self.lower) - self.params.joint_limit_margin
            saturated = free & (to_limit <= 1e-6) & (np.abs(qdot) > 1e-12)
            if not saturated.any():
                break
            free &= ~saturated
            if free.sum() < 6:
                break
            inverse, null, _ = self._inverse(self._jac, free)
            qdot = self._joint_velocity(inverse, null, target)
        if free.all():
            return inverse, null, qdot, 1.0
        tracks = free.sum() >= 6 and _norm(self._jac @ (inverse @ target) - target) <= 0.05 * _norm(target)
        to_limit = np.where(qdot > 0, self.upper - self.q, self.q - self.lower) - self.params.joint_limit_margin
        if tracks and not ((to_limit <= 1e-6) & (np.abs(qdot) > 1e-12)).any():
            return inverse, null, qdot, 1.0
        flags.add(ServoCode.HALT_FOR_JOINT_LIMIT)
        return inverse, null, qdot, 0.0

    def _condition(self, jac):
        s = np.linalg.svd(jac, compute_uv=False)
        return s[0] / max(s[-1], 1e-12)

    def _joint_velocity(self, inverse, null, twist):
        p = self.params
        activity = min(1.0, _norm(twist[:3]) / p.max_linear_speed + _norm(twist[3:]) / p.max_angular_speed)
        centring = p.nullspace_gain * activity * (self.mid - self.q) / self.half_range
        return inverse @ twist + null @ centring

    def _joint_scale(self, qdot, flags):
        """Uniform scale <= 1 that keeps joint speeds rated and brakes joints near their limits."""
        p = self.params
        speed = np.abs(qdot)
        moving = speed > 1e-12
        if not moving.any():
            return 1.0
        to_limit = np.where(qdot > 0, self.upper - self.q, self.q - self.lower) - p.joint_limit_margin
        # linear ramp to the margin, with a floor so that the joint reaches it (the hard limit stops it there)
        braking = np.where(to_limit > 0, self.vmax * np.clip(to_limit / p.joint_braking_distance,
                                                             _MIN_BRAKING_SCALE, 1.0), 0.0)
        brake_scale = np.min(braking[moving] / speed[moving])
        speed_scale = np.min(self.vmax[moving] / speed[moving])
        if brake_scale < 1.0:
            flags.add(ServoCode.HALT_FOR_JOINT_LIMIT if brake_scale <= 1e-9 else ServoCode.DECELERATE_FOR_JOINT_LIMIT)
        return min(1.0, brake_scale, speed_scale)

    def _singularity_scale(self, qdot, condition, dt, flags):
        p = self.params
        if condition < p.lower_singularity_threshold or not qdot.any():
            return 1.0
        ahead = self._condition(self.model.tool_jacobian(self.q + qdot * dt)[1])
        if ahead <= condition:
            self._singularity_halted = False
            return 1.0
        # Hysteresis: once halted, motion toward the singularity stays halted (no creeping
        # up to the threshold in ever smaller steps) until the command turns away from it.
        if condition >= p.hard_stop_singularity_threshold or self._singularity_halted:
            flags.add(ServoCode.HALT_FOR_SINGULARITY)
            return 0.0
        span = p.hard_stop_singularity_threshold - p.lower_singularity_threshold
        flags.add(ServoCode.DECELERATE_FOR_SINGULARITY)
        # the floor makes the tool reach the hard threshold (and halt there) instead of creeping toward it
        return max(_MIN_SINGULARITY_SCALE, (p.hard_stop_singularity_threshold - condition) / span)

    def _smooth(self, target, dt):
        """Toward ``target`` at the acceleration limits, within the speed limits (which may just have dropped)."""
        p = self.params
        delta = target - self.twist
        return np.concatenate([
            _clamp_norm(self.twist[:3] + _clamp_norm(delta[:3], p.linear_acceleration * dt), p.max_linear_speed),
            _clamp_norm(self.twist[3:] + _clamp_norm(delta[3:], p.angular_acceleration * dt), p.max_angular_speed),
        ])

    def _hard_limits(self, qdot, dt, flags):
        """Scale so that the integrated step stays inside the joint bounds and the rated speeds."""
        speed = np.abs(qdot)
        moving = speed > 1e-12
        if not moving.any():
            return qdot
        room = np.maximum(np.where(qdot > 0, self.upper - self.q, self.q - self.lower) - self.params.joint_limit_margin, 0.0)
        scale = min(1.0, np.min(room[moving] / (speed[moving] * dt)), np.min(self.vmax[moving] / speed[moving]))
        if scale < 1.0 - 1e-9 and np.min(room[moving] / (speed[moving] * dt)) < 1.0:
            flags.add(ServoCode.HALT_FOR_JOINT_LIMIT)
        return qdot * scale

    def _step_allowed(self, q_next, condition, flags):
        """Reject a step that leaves the workspace box (or goes further out) or reaches the hard singularity."""
        pose, jac = self.model.tool_jacobian(q_next)
        p_now, p_next = self._pose.translation, pose.translation
        outside_now = np.maximum(self.ws_lo - p_now, 0) + np.maximum(p_now - self.ws_hi, 0)
        outside_next = np.maximum(self.ws_lo - p_next, 0) + np.maximum(p_next - self.ws_hi, 0)
        if np.any(outside_next > outside_now + 1e-12):
            flags.add(ServoCode.HALT_FOR_WORKSPACE)
            return None
        if condition < self.params.lower_singularity_threshold:
            return pose, jac
        condition_next = self._condition(jac)
        if condition_next >= self.params.hard_stop_singularity_threshold and condition_next > condition:
            flags.add(ServoCode.HALT_FOR_SINGULARITY)
            self._singularity_halted = True
            return None
        return pose, jac

    # -- one control period ----------------------------------------------------------------
    def step(self, command: JogCommand | None, now: float, dt: float) -> JogStep:
        """Advance one control period of ``dt`` s at time ``now`` (s) with the latest ``command``."""
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        flags = set()
        self._dt = dt
        target, code, message = self._target_twist(command, now)
        self.holding = self._holds(target)
        if self.holding:
            return self._hold(code, message, dt, flags)
        target = self._workspace_clip(target, flags)
        inverse, null, condition = self._inverse(self._jac)
        self._condition_now = condition
        qdot_target = self._joint_velocity(inverse, null, target)
        inverse, null, qdot_target, scale = self._lock_saturated(inverse, null, target, qdot_target, flags)
        scale *= self._singularity_scale(qdot_target, condition, dt, flags)
        scale *= self._joint_scale(qdot_target * scale, flags)
        twist = self._workspace_clip(self._smooth(target * scale, dt), flags)
        qdot = self._hard_limits(self._joint_velocity(inverse, null, twist), dt, flags)
        if self.guard is not None:
            if qdot.any():  # a still arm needs no distances (the next motion measures at once when due)
                self.guard.before_step(self.q, now)
            qdot = self.guard.limit(qdot, dt, self.params.max_linear_speed, flags)
        q_next = self.q + qdot * dt
        jac_now = self._jac
        allowed = self._step_allowed(q_next, condition, flags) if qdot.any() else None
        if allowed is None:
            qdot = np.zeros_like(qdot)
            twist = np.zeros(6)
        else:
            self.q = q_next
            self._pose, self._jac = allowed
            self._condition_now = None
            twist = jac_now @ qdot
            if self.guard is not None:
                self.guard.advance(qdot, dt)
        self.twist = twist
        return self._result(qdot, twist, code, message, condition, flags)

    def _holds(self, target) -> bool:
        """No motion asked of a still arm (the smoothing's twist is zero too)."""
        return not target.any() and not self.twist.any()

    def _hold(self, code, message, dt, flags) -> JogStep:
        """A still arm asked for no motion: every stage of :meth:`step` gives zero, so nothing is solved (the
        arm's idle periods cost a fraction of a moving one's); the collision guard still says why it holds."""
        qdot = np.zeros(self.model.nq)
        if self.guard is not None:
            qdot = self.guard.limit(qdot, dt, self.params.max_linear_speed, flags)
        if self._condition_now is None:
            self._condition_now = self._condition(self._jac)
        return self._result(qdot, np.zeros(6), code, message, self._condition_now, flags)

    def _result(self, qdot, twist, code, message, condition, flags) -> JogStep:
        if ServoCode.CONTACT_STOP in flags:  # latched: says why even when the commands have stopped
            code, message = ServoCode.CONTACT_STOP, self.guard.describe()
        elif code == ServoCode.NO_WARNING:
            for flag in _HALT_ORDER:
                if flag in flags:
                    code = flag
                    message = self.guard.describe() if flag in _COLLISION_CODES else flag.name.lower().replace("_", " ")
                    break
        return JogStep(q=self.q.copy(), qdot=qdot, twist=twist, code=code, message=message,
                       condition=float(condition), flags=flags)
