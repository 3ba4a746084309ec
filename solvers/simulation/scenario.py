"""A simulation scenario: the paper's section 4 by default, every value overridable and checked.

Reading of the paper's timing: ``t_ini = 0``, ``t_final = 40 s``; its ``t_0 = 0.1 s`` is read as the
sampling (control) period, and the low-speed optimisation runs only in ``[t1, t2] = [3, 37] s``
(outside it every resolver runs as plain pinv, as the paper does).

The window belongs to the manoeuvre: when the duration changes and no window is given, the
window keeps its place in the run, [3, 37] s of 40 s becoming [1.5, 18.5] s of 20 s. The HTTP
API and the CLI both build their scenarios through :meth:`Scenario.with_changes`, so they agree.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..parameters import UnknownResolverError, resolver_spec
from ..friction import PARAMETER_RANGES, FieldValueError, FrictionParameterError, FrictionParameters
from ..limits import DEFAULT_POSITION_GAIN, MIN_CONTROL_PERIOD  # 1e-5 s: also keeps theta_ddot = delta theta_dot / h finite
from ..robot import PAPER_STRIBECK_VELOCITY
from .plants import PLANTS
from .plants.servo import ServoParameterError, ServoParameters, physics_steps_per_period
from .trajectory import ORIENTATION_CONVENTIONS

#: Largest number of control steps one run may take (e.g. 200 s at 1 kHz): bounds memory
#: (~1 kB per step of series) and time, so a client cannot ask for 1e9 steps.
MAX_STEPS = 200_000
#: Largest |coordinate| of the base and goal positions, m: keeps the path's twist and torques finite.
MAX_POSITION = 1e4
#: Largest number of friction sub-steps over a run (control steps x sub-steps per step).
MAX_FRICTION_SUBSTEPS = 4_000_000
#: Paper section 4.2: theta_ini = [-50, -170, 150, -60, 130, 170, 0] deg.
PAPER_Q0 = tuple(float(v) for v in np.deg2rad([-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0]))
#: Paper section 4: the run, and the optimisation window [t1, t2] within it, s.
PAPER_DURATION = 40.0
PAPER_WINDOW = (3.0, 37.0)
#: Paper section 4.2: x_e = [9.5, 0, 3.0, 0, -0.5, -2.0] (m, then orientation in rad).
PAPER_TARGET_POSE = (9.5, 0.0, 3.0, 0.0, -0.5, -2.0)
TASKS = ("pose", "position")
#: Largest number of physics steps of a servo-plant run (control steps x physics steps per period):
#: 4e6 is 40 s at 10 us (the default 25 us takes 1.6e6), a few seconds of compiled stepping.
MAX_PHYSICS_STEPS = 4_000_000
#: Shortest physics step, s.
MIN_PHYSICS_STEP = 1e-6
#: Longest window ramp, s.
MAX_WINDOW_BLEND = 1e3
#: Accepted v_s, rad/s: below ~1e-6 the resolvers' scaled problems (and g of the friction) overflow.
STRIBECK_VELOCITY_RANGE = PARAMETER_RANGES["stribeck_velocity"]


class ScenarioError(FieldValueError):
    """A scenario value is invalid; the message starts with the field name, also in ``field``."""


@dataclass(frozen=True)
class Scenario:
    """One manoeuvre to simulate (defaults: paper section 4).

    Attributes:
        duration: t_final, s (t_ini = 0).
        control_period: resolver period h, s; must divide ``duration`` (paper's t_0 = 0.1 s).
        window: [t1, t2], s: where the resolver optimises (elsewhere plain pinv) and the metrics
            apply. None (the default): the paper's [3, 37] s of 40 s, scaled to ``duration``.
        window_blend: the ramp, s, over which the resolver's answer is blended in before t1 and out
            after t2 (:func:`solvers.stepping.window_weights`); 0 switches at t1 and t2, as the
            paper does. None (the default): each resolver's own (:meth:`window_blend_for`).
        q0: initial joint angles, rad (theta_ini).
        base_position: initial base position, m.
        base_orientation: initial base attitude, quaternion xyzw.
        target_pose: goal [x, y, z, o1, o2, o3]: position in m, orientation in rad read by
            ``orientation_convention``.
        orientation_convention: ``rpy`` (R = Rz(o3) Ry(o2) Rx(o1)) or ``rotvec``.
        task: ``pose`` (6-D twist) or ``position`` (3-D, orientation left free).
        clik_gain: K of the closed-loop correction, 1/s; K h < 2 for a stable loop.
        stribeck_velocity: v_s, rad/s (paper: 0.2 deg/s): one value for every joint, or a tuple of
            one per joint (m/s for a prismatic joint). The resolvers get the per-joint floors
            (:func:`solvers.resolvers.resolve`) and the metrics count each joint against its own;
            the friction model (eq. 6) takes one theta_dot_e: ``friction.stribeck_velocity``, else
            the smallest of the floors (:meth:`friction_stribeck_velocity`).
        friction: friction model parameters (eq. 6).
        seed: seed of the ``paper`` friction mode's random bristle state.
        velocity_jump_threshold: |delta theta_dot_i| per step that counts as a jump, rad/s.
        friction_substep: longest LuGre sub-step of the kinematic plant's friction, s (each control
            period is split evenly).
        plant: ``kinematic`` (the command is the motion) or ``servo`` (dynamics, friction and a
            joint servo in the loop), :mod:`.plants`.
        physics_step: longest step of the servo plant's integrator, s (each control period is
            split evenly).
        servo: the servo plant's joint servo (:class:`~.plants.servo.ServoParameters`).
        friction_scale: per-joint factor on the friction torque (sigma0, sigma1, sigma2, T_c and
            T_s scaled together, so g and the bristle dynamics are unchanged), both plants;
            ``None`` means 1 for every joint (the paper's single parameter set).
        position_limit_gain: fraction of the gap to a position limit a joint may close per control
            period, (0, 1] (:mod:`solvers.limits`; the robot's limits apply to every command).
        goal_position_tolerance: final position error (m) up to which the goal counts as reached.
        goal_orientation_tolerance: final orientation error (rad) up to which it counts as reached.
    """

    duration: float = PAPER_DURATION
    control_period: float = 0.1
    window: tuple[float, float] | None = None
    window_blend: float | None = None
    q0: tuple[float, ...] = PAPER_Q0
    base_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    target_pose: tuple[float, ...] = PAPER_TARGET_POSE
    orientation_convention: Literal["rpy", "rotvec"] = "rpy"
    task: Literal["pose", "position"] = "pose"
    clik_gain: float = 1.0
    stribeck_velocity: float | tuple[float, ...] = PAPER_STRIBECK_VELOCITY
    friction: FrictionParameters = field(default_factory=FrictionParameters)
    seed: int = 0
    velocity_jump_threshold: float = float(np.deg2rad(0.5))
    friction_substep: float = 1e-3
    plant: Literal["kinematic", "servo"] = "kinematic"
    physics_step: float = 2.5e-5
    servo: ServoParameters = field(default_factory=ServoParameters)
    friction_scale: tuple[float, ...] | None = None
    position_limit_gain: float = DEFAULT_POSITION_GAIN
    goal_position_tolerance: float = 1e-2
    goal_orientation_tolerance: float = 1e-2

    def __post_init__(self) -> None:
        """Normalise the vectors and check every field, naming the first bad one (:class:`ScenarioError`)."""
        self._normalise()
        self._check_timing()
        self._check_poses()
        self._check_loop()
        self._check_friction()
        self._check_plant()

    def _normalise(self) -> None:
        """The default window scaled to the duration; vectors as tuples of floats; numbers finite."""
        if self.window is None:
            _number("duration", self.duration)
            object.__setattr__(self, "window", _scaled_window(PAPER_WINDOW, PAPER_DURATION, self.duration))
        for name, length in (("window", 2), ("q0", None), ("base_position", 3), ("base_orientation", 4), ("target_pose", 6)):
            object.__setattr__(self, name, _vector(name, getattr(self, name), length))
        if isinstance(self.stribeck_velocity, (tuple, list, np.ndarray)):  # one floor per joint
            object.__setattr__(self, "stribeck_velocity", _vector("stribeck_velocity", self.stribeck_velocity, len(self.q0)))
        else:
            _number("stribeck_velocity", self.stribeck_velocity)
        for name in ("duration", "control_period", "clik_gain", "velocity_jump_threshold",
                     "friction_substep", "physics_step",
                     "position_limit_gain", "goal_position_tolerance", "goal_orientation_tolerance"):
            _number(name, getattr(self, name))

    def _check_timing(self) -> None:
        """The duration, a control period dividing it (within the step bounds), the window and its ramp."""
        if self.duration <= 0:
            raise ScenarioError("duration", f"must be > 0, got {self.duration!r}")
        steps = self.duration / self.control_period if self.control_period > 0 else math.nan
        if self.control_period <= 0 or abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            raise ScenarioError(
                "control_period", f"must be > 0 and divide duration ({self.duration} s), got {self.control_period!r}"
            )
        if self.control_period < MIN_CONTROL_PERIOD:
            raise ScenarioError("control_period", f"must be >= {MIN_CONTROL_PERIOD:g} s, got {self.control_period!r}")
        if round(steps) > MAX_STEPS:
            raise ScenarioError(
                "control_period", f"duration / control_period = {round(steps)} steps exceeds the limit of {MAX_STEPS}"
            )
        t1, t2 = self.window
        if not 0.0 <= t1 <= t2 <= self.duration:
            raise ScenarioError("window", f"must satisfy 0 <= t1 <= t2 <= duration, got {self.window}")
        if self.window_blend is not None:
            _number("window_blend", self.window_blend)
            if not 0.0 <= self.window_blend <= MAX_WINDOW_BLEND:
                raise ScenarioError("window_blend", f"must be in [0, {MAX_WINDOW_BLEND:g}] s, got {self.window_blend!r}")

    def _check_poses(self) -> None:
        """The base and goal positions within range, q0 not empty, the base attitude, the goal's convention."""
        for name, values in (("base_position", self.base_position), ("target_pose", self.target_pose[:3])):
            if max(abs(v) for v in values) > MAX_POSITION:
                raise ScenarioError(name, f"positions must be within +-{MAX_POSITION:g} m, got {values}")
        if len(self.q0) == 0:
            raise ScenarioError("q0", "must list one angle per joint")
        if np.linalg.norm(self.base_orientation) < 1e-9:
            raise ScenarioError("base_orientation", "quaternion must have a non-zero norm")
        if self.orientation_convention not in ORIENTATION_CONVENTIONS:
            raise ScenarioError(
                "orientation_convention", f"must be one of {', '.join(ORIENTATION_CONVENTIONS)}, got {self.orientation_convention!r}"
            )

    def _check_loop(self) -> None:
        """The task, a stable CLIK gain, v_s in range, the limit gain and the positive tolerances."""
        if self.task not in TASKS:
            raise ScenarioError("task", f"must be one of {', '.join(TASKS)}, got {self.task!r}")
        if self.clik_gain < 0 or self.clik_gain * self.control_period >= 2.0:
            raise ScenarioError(
                "clik_gain", f"must satisfy 0 <= clik_gain * control_period < 2 (stable loop), got {self.clik_gain!r}"
            )
        low, high = STRIBECK_VELOCITY_RANGE
        floors = self.joint_stribeck_velocity(len(self.q0))
        if not np.all((floors >= low) & (floors <= high)):
            each = " per joint (m/s for a prismatic joint)" if isinstance(self.stribeck_velocity, tuple) else " rad/s"
            raise ScenarioError("stribeck_velocity", f"must be in [{low:g}, {high:g}]{each}, got {self.stribeck_velocity!r}")
        if not 0.0 < self.position_limit_gain <= 1.0:
            raise ScenarioError("position_limit_gain", f"must be in (0, 1], got {self.position_limit_gain!r}")
        for name in ("velocity_jump_threshold", "friction_substep", "goal_position_tolerance", "goal_orientation_tolerance"):
            if getattr(self, name) <= 0:
                raise ScenarioError(name, f"must be > 0, got {getattr(self, name)!r}")

    def _check_friction(self) -> None:
        """The friction sub-steps of the run within bounds, the seed, and the friction block."""
        if self.steps * self.friction_substeps > MAX_FRICTION_SUBSTEPS:
            raise ScenarioError(
                "friction_substep",
                f"{self.steps} steps x {self.friction_substeps} sub-steps exceeds the limit of {MAX_FRICTION_SUBSTEPS}",
            )
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or self.seed < 0:
            raise ScenarioError("seed", f"must be an integer >= 0, got {self.seed!r}")
        if not isinstance(self.friction, FrictionParameters):
            raise ScenarioError("friction", "must be a FrictionParameters")
        try:
            self.friction.check()
        except FrictionParameterError as exc:
            raise ScenarioError(f"friction.{exc.field}", exc.reason) from None

    def window_blend_for(self, resolver_name: str) -> float:
        """The window ramp of a run with ``resolver_name``, s: :attr:`window_blend`, else the
        resolver's registered one (:attr:`solvers.parameters.ResolverSpec.window_blend`: the qp
        ramps over 2 s; pinv and the paper's gpm switch at t1 and t2)."""
        if self.window_blend is not None:
            return self.window_blend
        try:
            return resolver_spec(resolver_name).window_blend
        except UnknownResolverError:
            return 0.0

    def _check_plant(self) -> None:
        """The plant, its physics step and run size, the servo block and the friction scale."""
        if self.plant not in PLANTS:
            raise ScenarioError("plant", f"must be one of {', '.join(PLANTS)}, got {self.plant!r}")
        if not MIN_PHYSICS_STEP <= self.physics_step <= self.control_period:
            raise ScenarioError(
                "physics_step", f"must be in [{MIN_PHYSICS_STEP:g} s, control_period = {self.control_period:g} s], got {self.physics_step!r}"
            )
        if self.plant == "servo" and self.physics_steps > MAX_PHYSICS_STEPS:
            raise ScenarioError(
                "physics_step",
                f"{self.steps} control steps x {physics_steps_per_period(self.control_period, self.physics_step)} physics "
                f"steps = {self.physics_steps} exceeds the limit of {MAX_PHYSICS_STEPS} physics steps per run",
            )
        if isinstance(self.servo, dict):
            try:
                object.__setattr__(self, "servo", ServoParameters(**self.servo))
            except TypeError as exc:
                raise ScenarioError("servo", str(exc)) from None
        if not isinstance(self.servo, ServoParameters):
            raise ScenarioError("servo", "must be a ServoParameters")
        if isinstance(self.servo.torque_limit, list):
            object.__setattr__(self, "servo", dataclasses.replace(self.servo, torque_limit=tuple(self.servo.torque_limit)))
        try:
            self.servo.check(len(self.q0))
        except ServoParameterError as exc:
            raise ScenarioError(f"servo.{exc.field}", exc.reason) from None
        if self.friction_scale is not None:
            object.__setattr__(self, "friction_scale", _vector("friction_scale", self.friction_scale, len(self.q0)))
            if min(self.friction_scale) < 0 or max(self.friction_scale) > 1e6:
                raise ScenarioError("friction_scale", f"must be in [0, 1e6] per joint, got {self.friction_scale}")
            # The servo plant integrates each joint's LuGre bristle state, whose dynamics divide by
            # sigma0 (eq. 6): a joint with all its friction scaled to zero has none to integrate.
            if self.plant == "servo" and min(self.friction_scale) == 0:
                raise ScenarioError("friction_scale", "must be > 0 per joint on the servo plant (its bristle "
                                    "dynamics divide by sigma0): give a small factor such as 1e-6 for a nearly "
                                    f"frictionless joint, or friction.mode 'none', got {list(self.friction_scale)}")

    @property
    def physics_steps(self) -> int:
        """Physics steps of a servo-plant run: control steps x steps per control period."""
        return self.steps * physics_steps_per_period(self.control_period, self.physics_step)

    def joint_friction_scale(self, joints: int) -> np.ndarray:
        """The per-joint friction factor (ones when ``friction_scale`` is None)."""
        return np.ones(joints) if self.friction_scale is None else np.asarray(self.friction_scale, dtype=float)

    def joint_stribeck_velocity(self, joints: int) -> np.ndarray:
        """Each joint's floor v_s,i (rad/s, m/s for a prismatic joint): ``stribeck_velocity`` per joint."""
        return np.broadcast_to(np.asarray(self.stribeck_velocity, dtype=float), (joints,)).copy()

    @property
    def friction_stribeck_velocity(self) -> float:
        """theta_dot_e of the friction model (eq. 6): ``friction.stribeck_velocity`` if given, else
        v_s, the smallest floor when there is one per joint (the compiled servo plant takes one value)."""
        if self.friction.stribeck_velocity is not None:
            return float(self.friction.stribeck_velocity)
        return float(np.min(self.stribeck_velocity))

    @property
    def steps(self) -> int:
        """Number of control periods; the run has ``steps + 1`` samples, t_k = k h."""
        return int(round(self.duration / self.control_period))

    @property
    def friction_substeps(self) -> int:
        """LuGre sub-steps per control period (at least one, each <= ``friction_substep``)."""
        return max(1, math.ceil(self.control_period / self.friction_substep - 1e-9))

    def with_changes(self, **changes: Any) -> "Scenario":
        """A copy with some fields replaced (validated again); ``friction`` and ``servo`` may be dicts of changes.

        A new ``duration`` without a ``window`` scales the window with it (module docstring).
        """
        if "duration" in changes and "window" not in changes:
            _number("duration", changes["duration"])
            changes["window"] = _scaled_window(self.window, self.duration, changes["duration"])
        for name in ("friction", "servo"):
            block = changes.get(name)
            if isinstance(block, dict):
                try:
                    changes[name] = dataclasses.replace(getattr(self, name), **block)
                except TypeError as exc:
                    raise ScenarioError(name, str(exc)) from None
        try:
            return dataclasses.replace(self, **changes)
        except TypeError as exc:
            raise ScenarioError(next(iter(changes), "scenario"), str(exc)) from None

    @classmethod
    def for_robot(cls, robot, changes: dict[str, Any] | None = None) -> "Scenario":
        """A run of ``robot``: the paper's defaults, the robot's v_s (one or per joint) and its robot file's
        ``[defaults]`` (:attr:`solvers.robot.RobotDescription.scenario_defaults`), then ``changes``
        (a request's or the CLI's fields; ``friction`` and ``servo`` dicts merge key by key).

        The paper's ``q0`` and ``target_pose`` belong to the paper's arm: a robot whose file gives
        none must have them in ``changes``, else a :class:`ScenarioError` names the missing field.
        """
        changes = changes or {}
        _check_field_names(changes)
        floors = robot.stribeck_velocity
        merged: dict[str, Any] = {**robot.scenario_defaults}
        merged["stribeck_velocity"] = tuple(floors) if isinstance(floors, tuple) else float(floors)
        for key, value in changes.items():
            if key in ("friction", "servo") and isinstance(value, dict) and isinstance(merged.get(key), dict):
                value = {**merged[key], **value}
            merged[key] = value
        for name in ("q0", "target_pose"):
            if name not in merged:
                raise ScenarioError(name, f"robot {robot.name!r} has no default {name} (its robot file has no "
                                    f"[defaults] {name}): give {name}")
        return cls().with_changes(**merged)

    @classmethod
    def check_robot_defaults(cls, robot) -> None:
        """Check a robot file's ``[defaults]`` as a scenario (at load, not at the first run).

        Raises :class:`ScenarioError` whose field is ``defaults.<field>``. A missing ``q0`` or
        ``target_pose`` is no error here: a run then needs it (:meth:`for_robot`).
        """
        defaults = robot.scenario_defaults
        if not defaults:
            return
        stand_ins = {"q0": (0.0,) * robot.dof, "target_pose": (0.0,) * 6}
        try:
            cls.for_robot(robot, {k: v for k, v in stand_ins.items() if k not in defaults})
        except ScenarioError as exc:
            raise ScenarioError(f"defaults.{exc.field}", exc.reason) from None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of every field (tuples as lists, friction as a dict)."""
        out = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], base: "Scenario | None" = None) -> "Scenario":
        """Inverse of :meth:`to_dict`: ``data``'s fields over ``base`` (default: the paper's).

        Unknown keys are an error naming the key.
        """
        _check_field_names(data)
        return (base if base is not None else cls()).with_changes(**dict(data))


def _check_field_names(data: dict[str, Any]) -> None:
    """Unknown keys are an error naming the key."""
    names = {f.name for f in dataclasses.fields(Scenario)}
    for key in data:
        if key not in names:
            raise ScenarioError(key, "unknown scenario field")


def _scaled_window(window, duration: float, new_duration: float) -> tuple[float, float]:
    """``window`` of a run of ``duration`` s, at the same place in a run of ``new_duration`` s."""
    return tuple(t * new_duration / duration for t in window)


def _vector(name: str, value, length: int | None) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(name, f"must be a list of numbers, got {value!r}") from None
    if arr.ndim != 1 or (length is not None and arr.shape[0] != length):
        raise ScenarioError(name, f"must have {length if length is not None else 'one value per joint'} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(name, "must be finite numbers")
    return tuple(float(v) for v in arr)


def _number(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not math.isfinite(value):
        raise ScenarioError(name, f"must be a finite number, got {value!r}")
