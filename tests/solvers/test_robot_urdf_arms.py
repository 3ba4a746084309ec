"""Real arms from URDF on a spacecraft: the Franka Panda (7-DOF, fingers locked), the UR5 (6-DOF,
no null space) and the Kinova Jaco 2 (6-DOF, three continuous joints), their URDFs vendored
unchanged from example-robot-data (tests/robots/).

Each arm's J* is checked against a Pinocchio model built here independently (the URDF's root link
as the free-flyer, the fingers locked by buildReducedModel, the spacecraft body added to the root
body's inertia at the inverse mount pose, continuous joints as Pinocchio's own (cos, sin) joints),
not through solvers.model's loader.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from solvers.limits import velocity_bounds
from solvers.model import FreeFloatingModel
from solvers.resolvers import RESOLVER_NAMES, resolve
from solvers.parameters import resolver_spec
from solvers.robot import RobotDescriptionError, load_robot
from solvers.simulation import Scenario, simulate

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
ARMS = {"panda": (ROBOTS / "panda.toml", 7), "ur5": (ROBOTS / "ur5.toml", 6), "kinova": (ROBOTS / "kinova.toml", 6)}


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    path, dof = ARMS[request.param]
    return FreeFloatingModel(load_robot(path)), dof


def independent_model(robot) -> pin.Model:
    """The mounted, reduced arm built from Pinocchio's own calls: URDF with a free-flyer root,
    every joint but the arm's locked at the robot file's values, the base body merged into the
    root body (the base frame is the root link's frame times mount^-1)."""
    model = pin.buildModelFromUrdf(robot.urdf_path, pin.JointModelFreeFlyer())
    reference = pin.neutral(model)
    locked = dict(robot.locked)
    to_lock = []
    for joint_id in range(2, model.njoints):
        name = model.names[joint_id]
        if name not in robot.arm_joints:
            to_lock.append(joint_id)
            reference[model.idx_qs[joint_id]] = locked.get(name, 0.0)
    model = pin.buildReducedModel(model, to_lock, reference)
    mount = pin.SE3(pin.rpy.rpyToMatrix(*robot.mount_rpy), np.array(robot.mount_position))
    base = pin.Inertia(robot.base.mass, np.array(robot.base.com), np.array(robot.base.inertia))
    model.inertias[1] = model.inertias[1] + mount.inverse().act(base)
    return model


def independent_generalized_jacobian(model: pin.Model, q_root: np.ndarray, frame: str) -> np.ndarray:
    """J* = J_m - J_b H_b^-1 H_bm (eq. 4) with numpy's solve, at the root link's configuration."""
    data = model.createData()
    mass = pin.crba(model, data, q_root)
    mass = np.triu(mass) + np.triu(mass, 1).T
    jac = pin.computeFrameJacobian(model, data, q_root, model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
    return jac[:, 6:] - jac[:, :6] @ np.linalg.solve(mass[:6, :6], mass[:6, 6:])


def test_the_arm_is_the_chain_to_the_end_effector_and_the_rest_is_locked(arm):
    model, dof = arm
    robot = model.robot
    assert model.dof == robot.dof == dof and model.model.nv == 6 + dof
    assert model.joint_names == robot.arm_joints
    if robot.name == "panda":
        assert model.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
        assert dict(robot.locked) == {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    # the whole URDF's mass plus the spacecraft's is in the model: locking welds, it removes nothing
    urdf_mass = sum(inertia.mass for inertia in pin.buildModelFromUrdf(robot.urdf_path).inertias)
    assert sum(inertia.mass for inertia in model.model.inertias) == pytest.approx(robot.base.mass + urdf_mass)


def test_meshes_are_referenced_but_not_needed(arm):
    model, _ = arm
    text = Path(model.robot.urdf_path).read_text()
    assert "package://" in text and "<mesh" in text  # the vendored files carry no mesh files


def test_generalized_jacobian_matches_an_independent_pinocchio_build(arm, rng):
    model, dof = arm
    robot = model.robot
    reference = independent_model(robot)
    if robot.name == "kinova":  # the loader's one angle per continuous joint, against Pinocchio's (cos, sin)
        assert [joint.nq for joint in reference.joints[2:]] == [2, 1, 1, 2, 1, 2]
        assert model.limits.position_lower[0] == -math.inf and model.limits.position_upper[3] == math.inf
    mount = pin.SE3(pin.rpy.rpyToMatrix(*robot.mount_rpy), np.array(robot.mount_position))
    limits = model.limits
    for _ in range(10):
        q = rng.uniform(np.maximum(limits.position_lower, -3.0), np.minimum(limits.position_upper, 3.0))
        base = pin.SE3(pin.Quaternion(rng.normal(size=4)).normalized().matrix(), rng.normal(size=3))
        ours = model.generalized_jacobian(model.configuration(q, base.translation, pin.Quaternion(base.rotation).coeffs()))
        root = base * mount  # the independent model's free-flyer is the root link
        # a continuous joint is (cos, sin) in Pinocchio's own model
        angles = [[math.cos(a), math.sin(a)] if reference.joints[i + 2].nq == 2 else [a] for i, a in enumerate(q)]
        q_root = np.concatenate([root.translation, pin.Quaternion(root.rotation).coeffs(), *angles])
        theirs = independent_generalized_jacobian(reference, q_root, robot.end_effector)
        assert ours.shape == (6, dof)
        assert np.allclose(ours, theirs, atol=1e-12 * max(1.0, np.abs(theirs).max()))


def test_momentum_stays_zero_along_a_short_simulation(arm):
    model, _ = arm
    scenario = Scenario.for_robot(model.robot, {"duration": 2.0})
    result = simulate(model, scenario, resolver_spec("qp").build())
    data = model.model.createData()
    base_speed = 0.0
    series = result.series
    q_full = np.hstack([series["base_position"], series["base_orientation"], series["q"]])
    velocity = np.hstack([series["base_velocity"], series["dq"]])
    assert np.abs(series["dq"]).max() > 1e-3
    for q, v in zip(q_full, velocity):
        momentum = pin.computeCentroidalMomentum(model.model, data, q, v).vector
        scale = model.model.inertias[1].mass * max(np.linalg.norm(v), 1e-12)
        assert np.linalg.norm(momentum) <= 1e-9 * scale
        base_speed = max(base_speed, np.linalg.norm(v[:6]))
    assert base_speed > 1e-6, "the arm's motion must move the free-floating base"


@pytest.mark.parametrize("resolver", RESOLVER_NAMES)
def test_every_resolver_answers_finite_values_with_honest_statuses(arm, resolver, rng):
    model, dof = arm
    limits = model.limits
    built = resolver_spec(resolver).build()
    for _ in range(15):
        q = rng.uniform(np.maximum(limits.position_lower, -3.0) + 0.1, np.minimum(limits.position_upper, 3.0) - 0.1)
        jacobian = model.generalized_jacobian(model.configuration(q))
        twist = rng.normal(scale=0.05, size=6)
        bounds = velocity_bounds(limits, q, 0.1)
        result = resolve(built, jacobian, twist, rng.normal(scale=0.01, size=dof), model.robot.stribeck_velocity,
                         bounds=bounds)
        assert np.all(np.isfinite(result.dq)) and result.status.value in ("ok", "degraded", "failed")
        assert np.all(result.dq >= bounds.lower - 1e-12) and np.all(result.dq <= bounds.upper + 1e-12)
        if result.status.value == "ok":
            assert np.linalg.norm(jacobian @ result.dq - twist) <= 1e-8 * max(1.0, np.linalg.norm(twist))
        else:
            assert result.diagnostics.notes, "a status other than ok says why"
        if dof == 6 and resolver != "pinv" and result.diagnostics.damping == 0.0:
            # full rank, no null space: the answer is the pseudo-inverse's, and the notes say so
            # (near a singularity the damped rank drops and a null space opens)
            pinv = resolve(resolver_spec("pinv").build(), jacobian, twist, np.zeros(dof), model.robot.stribeck_velocity,
                           bounds=bounds)
            assert np.allclose(result.dq, pinv.dq, atol=1e-9)
            assert "no_null_space" in [note.code for note in result.diagnostics.notes]


def test_the_urdf_velocity_limits_bound_every_command(arm):
    """A twist the arm could only follow beyond its URDF <limit velocity> is scaled into it."""
    model, dof = arm
    limits = model.limits
    q = np.array(model.robot.scenario_defaults["q0"])
    jacobian = model.generalized_jacobian(model.configuration(q))
    twist = np.array([3.0, -2.0, 2.0, 4.0, 3.0, -4.0])  # m/s and rad/s: far beyond a 2-3 rad/s joint
    for resolver in RESOLVER_NAMES:
        result = resolve(resolver_spec(resolver).build(), jacobian, twist, np.zeros(dof), model.robot.stribeck_velocity,
                         bounds=velocity_bounds(limits, q, 0.1))
        assert np.all(np.abs(result.dq) <= np.array(limits.velocity) * (1 + 1e-9)), resolver
        assert result.status.value != "ok", resolver
        assert result.diagnostics.limited_joints or result.diagnostics.limit_scale < 1.0, resolver


def test_the_urdf_position_limits_stop_a_joint_at_its_bound(arm):
    """At a position limit, no command moves the joint further out (limits from the URDF)."""
    model, dof = arm
    limits = model.limits
    q = np.array(model.robot.scenario_defaults["q0"])
    joint = 1
    q[joint] = limits.position_upper[joint]
    jacobian = model.generalized_jacobian(model.configuration(q))
    twist = jacobian[:, joint] * 0.05  # the motion of that joint moving further up
    bounds = velocity_bounds(limits, q, 0.1)
    assert bounds.upper[joint] == pytest.approx(0.0, abs=1e-12)
    for resolver in RESOLVER_NAMES:
        result = resolve(resolver_spec(resolver).build(), jacobian, twist, np.zeros(dof), model.robot.stribeck_velocity,
                         bounds=bounds)
        assert result.dq[joint] <= 1e-12, resolver


@pytest.mark.parametrize("resolver", RESOLVER_NAMES)
def test_the_default_manoeuvre_reaches_its_goal(arm, resolver):
    model, _ = arm
    scenario = Scenario.for_robot(model.robot)
    assert scenario.q0 == tuple(model.robot.scenario_defaults["q0"])
    result = simulate(model, scenario, resolver_spec(resolver).build())
    assert result.summary["goal_reached"], (result.summary["final_position_error"], result.summary["final_orientation_error"])
    assert result.summary["statuses"]["failed"] == 0


def test_a_robot_without_defaults_names_the_missing_field(tmp_path):
    toml = tmp_path / "bare.toml"
    toml.write_text(f'name = "bare"\nurdf = "{ROBOTS / "panda.urdf"}"\nend_effector = "panda_hand"\n')
    robot = load_robot(toml)
    assert robot.dof == 7
    from solvers.simulation import ScenarioError

    with pytest.raises(ScenarioError) as error:
        Scenario.for_robot(robot)
    assert error.value.field == "q0"
    with pytest.raises(ScenarioError) as error:
        Scenario.for_robot(robot, {"q0": [0.0, -0.7, 0.0, -2.3, 0.0, 1.5, 0.7]})
    assert error.value.field == "target_pose"


PANDA = f'''name = "panda"
urdf = "{ROBOTS / "panda.urdf"}"
end_effector = "panda_hand"
'''


@pytest.mark.parametrize(("extra", "words"), [
    ("joint = ['panda_joint1']\n", "panda.toml: unknown key 'joint'"),
    ("[base]\nmass = 10.0\ninertia = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nmas = 3\n", "panda.toml: base: unknown key 'mas'"),
    ("[base]\nmass = 10.0\ninertia = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n[mount]\nxyz = [0, 0, 1]\n",
     "panda.toml: mount: unknown key 'xyz'"),
    ("[defaults]\nq_0 = [0, 0, 0, 0, 0, 0, 0]\n", "panda.toml: defaults: unknown key 'q_0'"),
    ("[limits.panda_joint1]\nspeed = 1.0\n", "panda.toml: limits.panda_joint1: unknown key 'speed'"),
    ("[limits.panda_finger_joint1]\nvelocity = 1.0\n", "not an arm joint"),
    ("[locked]\npanda_joint1 = 0.0\n", "'panda_joint1' is an arm joint"),
    ("[locked]\npanda_finger_joint1 = 0.5\n", "outside its position limits"),
    ("joints = ['panda_joint1', 'panda_hand_joint']\n", "'panda_hand_joint' is not a movable joint"),
    ("joints = ['panda_joint2', 'panda_joint1']\n", "kinematic order"),
    ("[mount]\nposition = [0, 0, 1]\n", "mount needs a \\[base\\]"),
    ("[defaults]\nq0 = [0, 0, 0]\n", "defaults.q0 must be 7 finite numbers"),
])
def test_robot_file_mistakes_are_errors_naming_the_key_and_file(tmp_path, extra, words):
    toml = tmp_path / "panda.toml"
    toml.write_text(PANDA + extra)
    with pytest.raises(RobotDescriptionError, match=words):
        FreeFloatingModel(load_robot(toml))


def test_joints_and_locked_choose_the_arm_and_limits_can_be_overridden(tmp_path):
    """Locking joint 7 too leaves a 6-joint arm; the robot file's limits replace the URDF's."""
    toml = tmp_path / "panda.toml"
    toml.write_text(PANDA + textwrap.dedent("""\
        joints = ["panda_joint1", "panda_joint2", "panda_joint3", "panda_joint4", "panda_joint5", "panda_joint6"]
        stribeck_velocity = [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
        [locked]
        panda_joint7 = 0.5
        [limits.panda_joint2]
        position_lower = -1.0
        velocity = 0.5
        """))
    robot = load_robot(toml)
    model = FreeFloatingModel(robot)
    assert model.dof == 6 and model.joint_names[-1] == "panda_joint6" and robot.stribeck_velocity == 0.01
    assert model.limits.position_lower[1] == -1.0 and model.limits.position_upper[1] == 1.7628
    assert model.limits.velocity[1] == 0.5 and model.limits.torque[1] == 87.0
    # joint 7 locked at 0.5 rad: the hand sits where the 7-joint model puts it with q7 = 0.5
    full = FreeFloatingModel(load_robot(ROBOTS / "panda.toml"))
    q = np.array([0.1, -0.5, 0.2, -2.0, 0.3, 1.5])
    reduced_pose = model.end_effector_pose(model.configuration(q))
    full_pose = full.end_effector_pose(full.configuration(np.append(q, 0.5)))
    mount = pin.SE3(np.eye(3), np.array(full.robot.mount_position))  # this file floats the root link
    assert np.allclose((mount * reduced_pose).homogeneous, full_pose.homogeneous, atol=1e-12)


def test_a_prismatic_arm_joint_needs_its_own_floor(tmp_path):
    toml = tmp_path / "panda.toml"
    toml.write_text(PANDA + 'joints = ["panda_joint1", "panda_finger_joint1"]\n')
    with pytest.raises(RobotDescriptionError, match="prismatic.*m/s"):
        load_robot(toml)
    toml.write_text(PANDA + 'joints = ["panda_joint1", "panda_finger_joint1"]\nstribeck_velocity = [0.01, 0.01, 0.01]\n')
    with pytest.raises(RobotDescriptionError, match="2 entries"):
        load_robot(toml)


FLOORS = [0.0035] * 7 + [0.002]  # rad/s for the 7 revolute joints, m/s for the prismatic finger


def panda_with_finger(tmp_path) -> Path:
    """The Panda with its left finger (prismatic) as an eighth arm joint, tracking the finger."""
    toml = tmp_path / "panda_finger.toml"
    toml.write_text(textwrap.dedent(f"""\
        name = "panda_finger"
        urdf = "{ROBOTS / "panda.urdf"}"
        end_effector = "panda_leftfinger"
        stribeck_velocity = {FLOORS}
        [base]
        mass = 500.0
        inertia = [[80.0, 0.0, 0.0], [0.0, 80.0, 0.0], [0.0, 0.0, 60.0]]
        """))
    return toml


def test_per_joint_floors_hold_each_joint_above_its_own_floor(tmp_path, rng):
    """A prismatic joint with its floor in m/s: the QP keeps every joint above its own floor
    while J dq = x_dot, and pinv is the floor-weighted minimum norm solution S (J S)^+ x_dot."""
    robot = load_robot(panda_with_finger(tmp_path))
    assert robot.joint_types == ("revolute",) * 7 + ("prismatic",) and robot.stribeck_velocity == tuple(FLOORS)
    model = FreeFloatingModel(robot)
    floors = np.array(FLOORS)
    scale = floors / floors.min()
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02])
    jacobian = model.generalized_jacobian(model.configuration(q))
    reached = 0
    for _ in range(10):
        twist = rng.normal(scale=0.02, size=6)
        pinv = resolve(resolver_spec("pinv").build(), jacobian, twist, np.zeros(8), robot.stribeck_velocity)
        assert np.allclose(pinv.dq, scale * (np.linalg.pinv(jacobian * scale) @ twist), atol=1e-10)
        qp = resolve(resolver_spec("qp").build(), jacobian, twist, np.full(8, 0.01), robot.stribeck_velocity)
        assert np.all(np.isfinite(qp.dq)) and np.linalg.norm(jacobian @ qp.dq - twist) <= 1e-8
        below = tuple(np.flatnonzero(np.abs(qp.dq) < floors * (1 - 1e-6)))
        assert qp.diagnostics.joints_below_stribeck == below
        reached += not below
        assert "per_joint_floors" in [note.code for note in qp.diagnostics.notes]
    assert reached >= 8, "with a 2-D null space the QP clears every floor at most states"


def test_equal_per_joint_floors_are_the_plain_call(arm, rng):
    model, dof = arm
    jacobian = model.generalized_jacobian(model.configuration(np.array(model.robot.scenario_defaults["q0"])))
    twist = rng.normal(scale=0.02, size=6)
    for resolver in RESOLVER_NAMES:
        one = resolve(resolver_spec(resolver).build(), jacobian, twist, np.full(dof, 0.01), 0.0035)
        each = resolve(resolver_spec(resolver).build(), jacobian, twist, np.full(dof, 0.01), [0.0035] * dof)
        assert np.array_equal(one.dq, each.dq) and one.status == each.status


def test_the_simulator_takes_a_robots_per_joint_floors(tmp_path):
    """A robot with per-joint floors runs with them by default; a scenario's own value (one, or one
    per joint, each in [1e-6, 10]) replaces them, and a list of the wrong length names the field."""
    from solvers.simulation import ScenarioError

    robot = load_robot(panda_with_finger(tmp_path))
    changes = {"q0": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02], "target_pose": [0.3, 0.0, 0.5, 0.0, 0.0, 0.0]}
    scenario = Scenario.for_robot(robot, changes)
    assert scenario.stribeck_velocity == tuple(FLOORS) and scenario.to_dict()["stribeck_velocity"] == FLOORS
    assert scenario.friction_stribeck_velocity == min(FLOORS)  # the friction model's one theta_dot_e
    assert Scenario.for_robot(robot, {**changes, "stribeck_velocity": 0.002}).stribeck_velocity == 0.002
    for bad in ([0.002] * 7, [0.002] * 7 + [0.0]):
        with pytest.raises(ScenarioError) as error:
            Scenario.for_robot(robot, {**changes, "stribeck_velocity": bad})
        assert error.value.field == "stribeck_velocity"


def window_slow_fraction(result, floors) -> tuple[float, list[float]]:
    """low_speed_fraction and low_speed_time_s counted by hand from the returned series: window
    samples t1 <= t_k <= t2, joint i slow when |dq_i| < floors[i] (1 - 1e-6)."""
    sc = result.scenario
    h, (t1, t2) = sc.control_period, sc.window
    rows = [k for k, t in enumerate(result.series["t"]) if t1 - 1e-9 * h <= t <= t2 + 1e-9 * h]
    joints = len(floors)
    slow = [[abs(result.series["dq"][k, i]) < floors[i] * (1 - 1e-6) for i in range(joints)] for k in rows]
    return sum(map(sum, slow)) / (len(rows) * joints), [h * sum(row[i] for row in slow) for i in range(joints)]


def panda_run(resolver: str, stribeck_velocity):
    robot = load_robot(ARMS["panda"][0])
    scenario = Scenario.for_robot(robot, {"stribeck_velocity": stribeck_velocity, "duration": 10.0})
    return simulate(FreeFloatingModel(robot), scenario, resolver_spec(resolver).build())


@pytest.mark.parametrize("resolver", ["gpm", "qp"])
def test_a_list_of_equal_floors_is_the_scalar_run(resolver):
    """Seven equal per-joint floors: the same run, series and summary as the one v_s (timings aside)."""
    one, each = panda_run(resolver, 0.0035), panda_run(resolver, [0.0035] * 7)
    timing = ("wall_time_s", "solve_time_us")
    assert {k: v for k, v in one.summary.items() if k not in timing} == {k: v for k, v in each.summary.items() if k not in timing}
    for name, values in one.series.items():
        if name != "solve_time_us":
            assert np.array_equal(values, each.series[name]), name


def test_a_raised_floor_counts_that_joint_against_its_own_floor():
    """Joint 4's floor raised to 0.05 rad/s: the summary's share below v_s is the hand count of the
    returned series against each joint's own floor, not against the common 0.0035 rad/s."""
    floors = [0.0035] * 7
    floors[3] = 0.05
    result = panda_run("qp", floors)
    fraction, time_below = window_slow_fraction(result, floors)
    assert result.summary["low_speed_fraction"] == pytest.approx(fraction, abs=1e-12)
    assert result.summary["low_speed_time_s"] == pytest.approx(time_below, abs=1e-9)
    common, common_time = window_slow_fraction(result, [0.0035] * 7)
    assert fraction > common and time_below[3] > common_time[3]  # joint 4 spends time in [0.0035, 0.05)
    assert [a == pytest.approx(b) for a, b in zip(time_below, common_time)] == [True] * 3 + [False] + [True] * 3


def test_a_prismatic_joint_is_counted_against_its_floor_in_m_s(tmp_path):
    """The finger's run: the summary's share below v_s is the hand count with the finger's 0.002 m/s,
    the series' units say m/s for it, and its CSV columns carry m, m/s and N."""
    robot = load_robot(panda_with_finger(tmp_path))
    scenario = Scenario.for_robot(robot, {"q0": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02],
                                          "target_pose": [0.35, 0.05, 0.6, 3.14159, 0.0, 0.5], "duration": 4.0})
    result = simulate(FreeFloatingModel(robot), scenario, resolver_spec("qp").build())
    fraction, time_below = window_slow_fraction(result, FLOORS)
    assert result.summary["low_speed_fraction"] == pytest.approx(fraction, abs=1e-12)
    assert result.summary["low_speed_time_s"] == pytest.approx(time_below, abs=1e-9)
    assert result.joint_units == ("rad/s",) * 7 + ("m/s",)
    assert result.to_json_dict(5)["joint_units"] == ["rad/s"] * 7 + ["m/s"]
    header, _ = result.csv_columns()
    assert {"q_panda_finger_joint1_m", "dq_panda_finger_joint1_m_s", "dq_cmd_panda_finger_joint1_m_s",
            "ddq_panda_finger_joint1_m_s2", "tau_panda_finger_joint1_N", "dq_panda_joint7_rad_s"} <= set(header)
