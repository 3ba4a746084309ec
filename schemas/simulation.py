"""POST /v1/simulate and /v1/compare: the embedded simulator (paper section 4) over HTTP.

Every scenario field is optional and defaults to the paper's manoeuvre (section 4.2), the defaults
of :class:`solvers.simulation.Scenario`; the values shown here are stated once more because this
package imports no numerics (a test checks that they agree). Cross-field rules (control period
dividing the duration, window inside it, CLIK stability, run size) are checked by the simulator's
scenario and reported as 422 naming the field. A simulate request and each compare entry are
discriminated unions on ``resolver`` (:func:`schemas.resolvers.choice_union`); a simulate request
may omit it (the ``qp`` resolver), a compare entry may not.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, RootModel, field_validator

from .catalog import DEFAULT_ROBOT
from .common import (
    BasePose,
    JointAngles,
    RobotName,
    StribeckVelocities,
    WireModel,
    bounded,
    check_joint_vector,
    check_robot,
    one_or_per_joint,
)
from .limits import LimitOverrides, PositionLimitGain
from .resolvers import GpmParams, QpParams, choice_union


class _PaperScenario:
    """The defaults of :class:`solvers.simulation.Scenario` that the descriptions show."""

    duration = 40.0
    control_period = 0.1
    window = (3.0, 37.0)
    target_pose = (9.5, 0.0, 3.0, 0.0, -0.5, -2.0)
    friction_mode = "lugre"
    physics_step = 2.5e-5
    goal_position_tolerance = 0.01
    goal_orientation_tolerance = 0.01

    class servo:
        bandwidth = 30.0
        torque_limit = 200.0
        inertia_refresh = 0.005


_PAPER = _PaperScenario
# The simulator's names and bounds, stated here because this package imports no numerics
# (tests/schemas/test_simulation_constants.py checks them against solvers.simulation).
FRICTION_MODES = ("lugre", "paper", "none")
PLANTS = ("kinematic", "servo")
COMMAND_PROFILES = ("hold", "ramp")
DQ_NOW_SOURCES = ("measured", "command")
BANDWIDTH_RANGE = (0.0, 1e4)
TORQUE_LIMIT_RANGE = (1e-6, 1e9)
MIN_PHYSICS_STEP = 1e-6
MAX_PHYSICS_STEPS = 4_000_000
#: Most resolvers one compare request may run.
MAX_COMPARE = 8

Seconds = Annotated[float, Field(ge=0.0, le=86_400.0, allow_inf_nan=False)]


class FrictionOverrides(WireModel):
    """LuGre parameters of eq. 6 (SI rotational units); omitted fields keep the paper defaults."""

    mode: Literal[FRICTION_MODES] | None = Field(
        None, description=f"'lugre' (the ODE), 'paper' (random bristle state below v_s) or 'none'. Default {_PAPER.friction_mode!r}."
    )
    sigma0: float | None = Field(None, ge=1e-6, le=1e12, allow_inf_nan=False,
                                  description="Bristle stiffness, N m/rad (>= 1e-6 keeps g = T_c / sigma0 finite).")
    sigma1: float | None = Field(None, ge=0.0, le=1e12, allow_inf_nan=False, description="Bristle damping, N m s/rad.")
    sigma2: float | None = Field(None, ge=0.0, le=1e12, allow_inf_nan=False, description="Viscous coefficient, N m s/rad.")
    coulomb: float | None = Field(None, ge=1e-9, le=1e6, allow_inf_nan=False,
                                   description="Coulomb torque T_c, N m (>= 1e-9: smaller g = T_c / sigma0 underflows).")
    stiction: float | None = Field(None, ge=1e-9, le=1e6, allow_inf_nan=False, description="Stiction torque T_s >= T_c, N m.")
    stribeck_velocity: float | None = Field(
        None, gt=0.0, le=10.0, allow_inf_nan=False, description="Friction's theta_dot_e, rad/s; default the scenario's v_s."
    )
    bristle_range: float | None = Field(None, ge=0.0, le=1.0, allow_inf_nan=False, description="'paper' mode: z in [-r g, r g].")


TorqueLimit = Annotated[float, Field(ge=TORQUE_LIMIT_RANGE[0], le=TORQUE_LIMIT_RANGE[1], allow_inf_nan=False)]


class ServoOverrides(WireModel):
    """The servo plant's joint servo (a decoupled velocity PI on the base-eliminated inertia H*)."""

    bandwidth: float | None = Field(
        None, ge=BANDWIDTH_RANGE[0], le=BANDWIDTH_RANGE[1], allow_inf_nan=False,
        description=f"Velocity-loop bandwidth K, rad/s (0: no feedback). Default {_PAPER.servo.bandwidth:g}.",
    )
    integral_time: float | None = Field(
        None, gt=0.0, le=1e6, allow_inf_nan=False, description="PI integral time T_i, s. Default 4 / bandwidth (critically damped)."
    )
    torque_limit: one_or_per_joint(TorqueLimit) | None = Field(
        None, description=f"Motor torque limit, N m: one value or one per joint. Default {_PAPER.servo.torque_limit:g}."
    )
    command_profile: Literal[COMMAND_PROFILES] | None = Field(
        None, description="'hold' the command over the control period or 'ramp' it from the previous one. Default 'hold'."
    )
    dq_now: Literal[DQ_NOW_SOURCES] | None = Field(
        None, description="theta_dot_now given to the resolver: the 'measured' joint rate or the previous 'command'. Default 'measured'."
    )
    model_feedforward: bool | None = Field(None, description="Add H* theta_ddot_cmd + c* to the servo torque. Default true.")
    friction_feedforward: bool | None = Field(None, description="Add the Stribeck curve T_ss(theta_dot_cmd). Default false.")
    inertia_refresh: float | None = Field(
        None, ge=1e-6, le=10.0, allow_inf_nan=False,
        description=f"Period of the mass-matrix refresh from the plant's state, s. Default {_PAPER.servo.inertia_refresh:g}.",
    )


class ScenarioOverrides(WireModel):
    """Scenario fields (paper section 4.2 when omitted)."""

    robot: RobotName = DEFAULT_ROBOT
    duration: float | None = Field(None, gt=0.0, le=86_400.0, allow_inf_nan=False,
                                   description=f"t_final, s. Default {_PAPER.duration:g}.")
    control_period: float | None = Field(
        None, ge=1e-4, le=10.0, allow_inf_nan=False,
        description=f"Resolver period h, s; must divide duration. Default {_PAPER.control_period:g} (paper's t_0).",
    )
    window: list[Seconds] | None = Field(
        None, min_length=2, max_length=2,
        description=f"[t1, t2], s: where the resolver optimises (plain pinv elsewhere). Default {list(_PAPER.window)} "
        f"of {_PAPER.duration:g} s, scaled in proportion when only duration is given.",
    )
    window_blend: float | None = Field(
        None, ge=0.0, le=1e3, allow_inf_nan=False,
        description="Ramp, s, over which the resolver's answer is blended in before t1 and out after t2 (the "
        "command w theta_dot_opt + (1 - w) J*^+ x_dot, w smoothstep; series.window_weight); 0 switches at t1 and t2, "
        "as the paper does. Default: the resolver's own (qp 2 s; pinv and gpm 0).",
    )
    q0: JointAngles | None = Field(None, description="Initial joint angles, rad. Default: the paper's theta_ini.")
    base: BasePose | None = Field(None, description="Initial base pose; default origin, identity attitude.")
    target_pose: list[bounded(1e6)] | None = Field(
        None, min_length=6, max_length=6,
        description=f"Goal [x, y, z, o1, o2, o3]: position m (inertial), orientation rad per orientation_convention. "
        f"Default {list(_PAPER.target_pose)}.",
    )
    orientation_convention: Literal["rpy", "rotvec"] | None = Field(
        None, description="'rpy' (R = Rz(o3) Ry(o2) Rx(o1)) or 'rotvec'. Default 'rpy'."
    )
    task: Literal["pose", "position"] | None = Field(None, description="6-D pose task or 3-D position task. Default 'pose'.")
    clik_gain: float | None = Field(None, ge=0.0, le=1e4, allow_inf_nan=False,
                                    description="CLIK gain K, 1/s; K h < 2. Default 1.")
    stribeck_velocity: StribeckVelocities | None = None
    friction: FrictionOverrides | None = None
    seed: int | None = Field(None, ge=0, le=2**32 - 1, description="Seed of the 'paper' friction mode. Default 0.")
    plant: Literal[PLANTS] | None = Field(
        None, description="'kinematic' (the command is the motion; the paper's simulation) or 'servo' (rigid-body dynamics, "
        "LuGre friction and a torque-limited joint servo in the loop). Default 'kinematic'."
    )
    physics_step: float | None = Field(
        None, ge=MIN_PHYSICS_STEP, le=10.0, allow_inf_nan=False,
        description=f"Servo plant's integration step, s (<= control_period; each period split evenly). Default "
        f"{_PAPER.physics_step:g}. A servo run may take at most {MAX_PHYSICS_STEPS} physics steps.",
    )
    servo: ServoOverrides | None = None
    friction_scale: list[bounded(1e6)] | None = Field(
        None, description="Per-joint factor (>= 0; > 0 on the servo plant) on the friction torque (all LuGre torques scaled together). Default 1 per joint."
    )
    limits: LimitOverrides | None = Field(
        None, description="Tighter joint limits for this run (never looser than the robot's; 422 naming the field)."
    )
    position_limit_gain: PositionLimitGain | None = None
    goal_position_tolerance: float | None = Field(
        None, gt=0.0, le=1e6, allow_inf_nan=False,
        description=f"Final position error counted as reaching the goal (summary goal_reached), m. "
        f"Default {_PAPER.goal_position_tolerance:g}.",
    )
    goal_orientation_tolerance: float | None = Field(
        None, gt=0.0, le=10.0, allow_inf_nan=False,
        description=f"Final orientation error counted as reaching the goal, rad. Default {_PAPER.goal_orientation_tolerance:g}.",
    )

    _known_robot = field_validator("robot")(check_robot)
    _joint_lengths = field_validator("q0", "stribeck_velocity")(check_joint_vector)


#: Resolver of a simulate request that names none: the slack QP, the product's band-avoiding resolver.
DEFAULT_SIMULATE_RESOLVER = "qp"
#: One run: scenario overrides and a resolver choice, one variant per resolver; ``resolver`` may be
#: omitted (:data:`DEFAULT_SIMULATE_RESOLVER`), so ``{"robot": "panda"}`` runs that robot's defaults.
SimulateChoice = choice_union(ScenarioOverrides, "SimulateRequest", default=DEFAULT_SIMULATE_RESOLVER)


class SimulateRequest(RootModel[SimulateChoice]):
    """One run: a resolver (with its parameter block; default ``qp``) and scenario overrides,
    told apart by ``resolver``. ``.root`` is the variant."""


class CompareFields(WireModel):
    label: str | None = Field(None, max_length=64, description="Name of this variant in the output; default the resolver.")


#: One entry of a compare request (and a sweep's variant): a label and a resolver choice. Here
#: ``resolver`` stays required: an entry exists to name the resolver it compares.
CompareEntry = choice_union(CompareFields, "CompareEntry")


class CompareRequest(ScenarioOverrides):
    resolvers: list[CompareEntry] = Field(
        min_length=1, max_length=MAX_COMPARE,
        description=f"Resolvers to run on the same scenario, in order (at most {MAX_COMPARE}); "
        "the same resolver may appear twice with different blocks.",
    )


class SimulationSeries(WireModel):
    """Sampled series, one row per kept sample (decimated to about max_points)."""

    model_config = ConfigDict(extra="allow")

    t: list[float] = Field(description="Time, s.")
    q: list[list[float]] = Field(description="Joint angles, rad (m for a prismatic joint).")
    dq: list[list[float]] = Field(description="Measured joint velocities, per joint in joint_units (rad/s; m/s prismatic).")
    dq_cmd: list[list[float]] = Field(description="The resolver's commanded joint velocities, per joint in joint_units.")
    tau: list[list[float]] = Field(description="Motor torques (eq. 7), N m (N for a prismatic joint).")
    friction: list[list[float]] = Field(description="LuGre friction torques (eq. 6), N m (N for a prismatic joint).")
    ee_position: list[list[float]] = Field(description="End-effector position, inertial frame, m.")
    ee_orientation: list[list[float]] = Field(description="End-effector attitude, inertial frame, quaternion [x, y, z, w].")
    base_position: list[list[float]] = Field(description="Base position, inertial frame, m.")
    base_orientation: list[list[float]] = Field(description="Base attitude, quaternion [x, y, z, w].")
    base_velocity: list[list[float]] = Field(description="Base twist [v; omega] in the base frame, m/s and rad/s.")
    status: list[str] = Field(description="Resolver status per sample: ok | degraded | failed.")
    twist: list[list[float]] = Field(
        description="The commanded twist handed to the resolver at each step (path feed-forward plus CLIK), "
        "[v; omega] in the inertial frame, m/s and rad/s ([v] only for a position task): with q, base, dq_now "
        "and window_weight, what /v1/resolve needs to answer the step's dq_cmd."
    )
    dq_now: list[list[float]] = Field(
        description="theta_dot_now handed to the resolver at each step, per joint in joint_units: the previous "
        "command on the kinematic plant (and with servo.dq_now 'command'), the measured rate on the servo plant."
    )
    window_weight: list[float] = Field(
        description="The window weight of each step, in [0, 1]: 1 inside [t1, t2], 0 outside, in between on the "
        "window's ramps (the resolve request's window_weight)."
    )


#: Unit of one joint's velocity quantities.
JointVelocityUnit = Literal["rad/s", "m/s"]
JOINT_UNITS_DESCRIPTION = (
    "Per joint, the unit of its velocity quantities (series dq and dq_cmd, summary peak_dq, scenario "
    "stribeck_velocity): 'rad/s' for a revolute joint, 'm/s' for a prismatic one (from joint_types)."
)


class SimulateResponse(WireModel):
    resolver: str
    scenario: dict[str, Any] = Field(description="The full scenario that ran (all fields, SI).")
    joint_names: list[str]
    joint_types: list[Literal["revolute", "prismatic"]] = Field(
        description="Per joint: 'revolute' or 'prismatic'; a prismatic joint's q, dq, peak_dq and v_s are in m and m/s."
    )
    joint_units: list[JointVelocityUnit] = Field(description=JOINT_UNITS_DESCRIPTION)
    summary: dict[str, Any] = Field(description="The simulator's metrics over [t1, t2] (see docs/api.md).")
    series: SimulationSeries


class CompareResult(WireModel):
    label: str
    resolver: str
    summary: dict[str, Any]
    joint_units: list[JointVelocityUnit] = Field(description=JOINT_UNITS_DESCRIPTION)
    joint_names: list[str] | None = Field(None, description="With ?series=true only.")
    series: SimulationSeries | None = Field(None, description="With ?series=true only: as /v1/simulate gives it.")


class CompareResponse(WireModel):
    scenario: dict[str, Any]
    results: list[CompareResult] = Field(description="One summary per requested resolver, in order.")


__all__ = ["CompareRequest", "CompareResponse", "GpmParams", "QpParams", "ServoOverrides", "SimulateRequest", "SimulateResponse"]
