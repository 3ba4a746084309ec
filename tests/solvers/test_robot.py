"""Robot descriptions (solvers/robot/): the paper's tables as data, other DH tables, URDF robots."""

import math
import textwrap

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.model import FreeFloatingModel
from solvers.robot import (
    ROBOTS_DIR,
    DHRow,
    RobotDescriptionError,
    builtin_robot,
    builtin_robots,
    dh_placement,
    dh_to_urdf,
    load_robot,
    matrix_rpy,
    paper_arm,
    robot_from_dict,
    rpy_matrix,
)
from tests.conftest import measured_end_effector_twist

ANGLES = st.floats(min_value=-np.pi, max_value=np.pi, allow_nan=False)
LENGTHS = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)


def test_paper_arm_dh_table_is_table_1():
    rows = [(l.dh.alpha, l.dh.a, l.dh.theta_offset, l.dh.d) for l in paper_arm().links]
    half = np.pi / 2
    d1 = d7 = 1.2
    d2 = d3 = d5 = d6 = 0.53
    expected = [
        (0, 0, 0, d1), (half, 0, half, d2), (-half, 0, 0, d3 + 0.52 + d5),
        (0, 5.8, 0, 0), (0, 5.8, 0, 0), (half, 0, half, d6), (half, 0, 0, d7),
    ]
    assert np.allclose(rows, expected)
    robot = paper_arm()
    assert robot.mount_position == (-0.1, 0.0, 1.5) and robot.mount_rpy == (0.0, 0.0, 0.0)
    assert robot.stribeck_velocity == pytest.approx(np.deg2rad(0.2))


@settings(max_examples=50, deadline=None)
@given(alpha=ANGLES, a=LENGTHS, offset=ANGLES, d=LENGTHS)
def test_dh_placement_is_rx_tx_rz_tz(alpha, a, offset, d):
    """Craig's modified DH, composed independently from Pinocchio's elementary SE3 placements."""
    expected = (
        pin.SE3(pin.rpy.rpyToMatrix(alpha, 0, 0), np.zeros(3))
        * pin.SE3(np.eye(3), np.array([a, 0, 0]))
        * pin.SE3(pin.rpy.rpyToMatrix(0, 0, offset), np.zeros(3))
        * pin.SE3(np.eye(3), np.array([0, 0, d]))
    )
    assert np.allclose(dh_placement(DHRow(alpha, a, offset, d)), expected.homogeneous, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(roll=ANGLES, pitch=st.sampled_from([-np.pi / 2, np.pi / 2]) | ANGLES, yaw=ANGLES)
def test_rpy_round_trip_including_gimbal_lock(roll, pitch, yaw):
    rotation = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    assert np.allclose(rpy_matrix(roll, pitch, yaw), rotation, atol=1e-12)
    assert np.allclose(rpy_matrix(*matrix_rpy(rotation)), rotation, atol=1e-9)


def test_joint_placements_in_the_built_model_follow_the_table(paper_model):
    robot = paper_arm()
    mount = pin.SE3(np.eye(3), np.array(robot.mount_position))
    for i, link in enumerate(robot.links):
        placement = paper_model.model.jointPlacements[i + 2]
        expected = pin.SE3(dh_placement(link.dh))
        if i == 0:
            expected = mount * expected
        assert np.allclose(placement.homogeneous, expected.homogeneous, atol=1e-12), link.name


def test_builtin_robots_include_the_paper_arm_as_dh_and_as_urdf():
    robots = builtin_robots()
    assert robots["paper_arm"].source == "dh" and robots["paper_arm_urdf"].source == "urdf"
    assert all(robot.dof == 7 for robot in robots.values())
    assert builtin_robot("paper_arm") == robots["paper_arm"]
    with pytest.raises(RobotDescriptionError, match="paper_arm, paper_arm_urdf"):
        builtin_robot("nope")


def test_shipped_urdf_is_the_export_of_the_dh_description():
    """solvers/robots/paper_arm.urdf must not drift from paper_arm.toml."""
    assert (ROBOTS_DIR / "paper_arm.urdf").read_text() == dh_to_urdf(paper_arm())


def test_urdf_export_gives_the_same_generalized_jacobian(paper_model, rng):
    urdf_model = FreeFloatingModel(builtin_robot("paper_arm_urdf"))
    assert urdf_model.dof == 7 and urdf_model.joint_names == paper_model.joint_names
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 7)
        quat = rng.normal(size=4)
        position = rng.normal(size=3)
        dh = paper_model.kinematics(paper_model.configuration(q, position, quat))
        urdf = urdf_model.kinematics(urdf_model.configuration(q, position, quat))
        assert np.allclose(urdf.generalized_jacobian, dh.generalized_jacobian, atol=1e-12)
        assert np.allclose(urdf.base_jacobian, dh.base_jacobian, atol=1e-12)
        assert np.allclose(urdf.ee_position, dh.ee_position, atol=1e-12)
        assert np.allclose(urdf.ee_rotation, dh.ee_rotation, atol=1e-12)


TWO_LINK_URDF = textwrap.dedent(
    """\
    <?xml version="1.0"?>
    <robot name="two_link">
      <link name="hub">
        <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="50"/>
          <inertia ixx="5" ixy="0" ixz="0" iyy="5" iyz="0" izz="5"/></inertial>
      </link>
      <joint name="shoulder" type="{shoulder}">
        <parent link="hub"/><child link="upper"/>
        <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 1 0"/>
        <limit lower="-3" upper="3" effort="10" velocity="1"/>
      </joint>
      <link name="upper">
        <inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="2"/>
          <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial>
      </link>
      <joint name="slide" type="prismatic">
        <parent link="upper"/><child link="tool"/>
        <origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
        <limit lower="-0.5" upper="0.5" effort="10" velocity="1"/>
      </joint>
      <link name="tool">
        <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>
          <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
      </link>
    </robot>
    """
)


def write_urdf(tmp_path, shoulder="revolute", body=TWO_LINK_URDF):
    path = tmp_path / "two_link.urdf"
    path.write_text(body.format(shoulder=shoulder))
    toml = tmp_path / "two_link.toml"
    # the prismatic joint's floor is in m/s: a per-joint list is required
    toml.write_text('name = "two_link"\nurdf = "two_link.urdf"\nend_effector = "tool"\n'
                    'stribeck_velocity = [0.0035, 0.0035]\n')
    return toml


def test_small_urdf_with_revolute_and_prismatic_joints_conserves_momentum(tmp_path):
    """A hand-written URDF: root = free-floating base; J* predicts the tool motion of the
    momentum-conserving system (central difference, as for the paper arm)."""
    robot = load_robot(write_urdf(tmp_path))
    assert robot.source == "urdf" and robot.dof == 2
    model = FreeFloatingModel(robot)
    assert model.dof == 2 and model.joint_names == ("shoulder", "slide")
    q_full = model.configuration(np.array([0.3, 0.1]), [0.2, 0.0, 0.0], [0.1, 0.2, 0.3, 0.9])
    dq = np.array([0.4, -0.2])
    measured = measured_end_effector_twist(model, q_full, dq, dt=1e-5)
    predicted = model.generalized_jacobian(q_full) @ dq
    assert np.linalg.norm(measured - predicted) <= 1e-6 * np.linalg.norm(predicted)
    fixed = model.kinematics(q_full).fixed_base_jacobian @ dq
    assert np.linalg.norm(fixed - predicted) > 1e-3, "a 50 kg base must move noticeably"
    v = model.full_velocity(q_full, dq)
    hg = pin.computeCentroidalMomentum(model.model, model.model.createData(), q_full, v)
    assert np.linalg.norm(hg.vector) < 1e-12


def test_urdf_continuous_joint_is_one_angle_without_position_limit(tmp_path):
    """Pinocchio reads a continuous joint as (cos, sin); as an arm joint it is one angle, and the
    same model as the revolute one (its <limit lower upper> ignored)."""
    robot = load_robot(write_urdf(tmp_path, shoulder="continuous"))
    assert robot.limits.position_lower[0] == -math.inf and robot.limits.position_upper[0] == math.inf
    assert robot.limits.velocity[0] == 1.0  # rate and effort limits still apply
    model = FreeFloatingModel(robot)
    assert model.model.nq == 7 + 2 and model.dof == 2
    (tmp_path / "revolute").mkdir()
    revolute = FreeFloatingModel(load_robot(write_urdf(tmp_path / "revolute", shoulder="revolute")))
    q_full = model.configuration([4.0, 0.1])  # beyond the <limit upper="3"> the file carries
    assert np.allclose(model.generalized_jacobian(q_full), revolute.generalized_jacobian(q_full), atol=1e-12)


def test_urdf_missing_end_effector_lists_the_links(tmp_path):
    toml = write_urdf(tmp_path)
    toml.write_text('name = "two_link"\nurdf = "two_link.urdf"\nend_effector = "gripper"\n')
    with pytest.raises(RobotDescriptionError, match="no link or joint named 'gripper'.*tool"):
        load_robot(toml)


def test_urdf_massless_root_is_rejected(tmp_path):
    body = TWO_LINK_URDF.replace('<mass value="50"/>', '<mass value="0"/>')
    with pytest.raises(RobotDescriptionError, match="root link"):
        FreeFloatingModel(load_robot(write_urdf(tmp_path, body=body)))


def test_missing_urdf_file_is_named(tmp_path):
    with pytest.raises(RobotDescriptionError, match="ghost.urdf"):
        robot_from_dict({"name": "ghost", "urdf": str(tmp_path / "ghost.urdf")})


def paper_table():
    import tomllib

    with (ROBOTS_DIR / "paper_arm.toml").open("rb") as fh:
        return tomllib.load(fh)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.pop("base"), "base"),
        (lambda d: d.pop("links"), "links"),
        (lambda d: d["links"][2]["dh"].pop("alpha"), r"links\[2\]\.dh: missing key 'alpha'"),
        (lambda d: d["links"][1].update(mass=-3.0), r"links\[1\]: mass must be positive"),
        (lambda d: d["links"][3].update(inertia=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]), r"links\[3\]: inertia must be positive definite"),
        (lambda d: d["links"][3].update(inertia=[[1, 2, 0], [0, 1, 0], [0, 0, 1]]), r"links\[3\]: inertia must be symmetric"),
        (lambda d: d["links"][0].update(com=[0, 1]), r"links\[0\]\.com must be 3 finite numbers"),
        (lambda d: d["mount"].update(position=[0, 0, float("nan")]), "mount.position"),
        (lambda d: d.update(stribeck_velocity=-1.0), "stribeck_velocity"),
        (lambda d: d["links"][4].update(name="joint1"), "unique"),
        (lambda d: d.pop("name"), "name"),
    ],
)
def test_bad_dh_descriptions_name_the_offending_field(mutate, message):
    data = paper_table()
    mutate(data)
    with pytest.raises(RobotDescriptionError, match=message):
        robot_from_dict(data)


def test_bad_files_are_named(tmp_path):
    with pytest.raises(RobotDescriptionError, match="cannot read robot file"):
        load_robot(tmp_path / "absent.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("name = [unclosed\n")
    with pytest.raises(RobotDescriptionError, match="broken.toml: invalid TOML"):
        load_robot(broken)
    incomplete = tmp_path / "incomplete.toml"
    incomplete.write_text('name = "x"\n')
    with pytest.raises(RobotDescriptionError, match="incomplete.toml: .*links"):
        load_robot(incomplete)


def test_another_dh_table_loads_from_a_file_and_its_jacobian_is_physical(tmp_path):
    path = tmp_path / "three_link.toml"
    path.write_text(textwrap.dedent(
        """\
        name = "three_link"
        stribeck_velocity = 0.01
        end_effector = "flange"
        [base]
        mass = 200.0
        inertia = [[20, 0, 0], [0, 20, 0], [0, 0, 20]]
        [mount]
        position = [0.0, 0.0, 0.3]
        rpy = [0.0, 0.0, 0.5]
        [[links]]
        dh = { alpha = 0.0, a = 0.0, theta_offset = 0.0, d = 0.4 }
        mass = 5.0
        com = [0.0, 0.0, 0.2]
        inertia = [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.02]]
        [[links]]
        dh = { alpha = 1.5707963267948966, a = 0.0, theta_offset = 0.0, d = 0.0 }
        mass = 4.0
        com = [0.5, 0.0, 0.0]
        inertia = [[0.01, 0, 0], [0, 0.3, 0], [0, 0, 0.3]]
        [[links]]
        dh = { alpha = 0.0, a = 1.0, theta_offset = 0.0, d = 0.0 }
        mass = 3.0
        com = [0.4, 0.0, 0.0]
        inertia = [[0.01, 0, 0], [0, 0.2, 0], [0, 0, 0.2]]
        """
    ))
    robot = load_robot(path)
    assert robot.dof == 3 and robot.stribeck_velocity == 0.01 and robot.end_effector == "flange"
    model = FreeFloatingModel(robot)
    assert model.joint_names == ("joint1", "joint2", "joint3")
    q_full = model.configuration(np.array([0.2, -0.4, 0.9]), [1.0, 0.0, 0.0], [0.0, 0.1, 0.0, 1.0])
    dq = np.array([0.3, -0.2, 0.5])
    measured = measured_end_effector_twist(model, q_full, dq, dt=1e-5)
    predicted = model.generalized_jacobian(q_full) @ dq
    assert np.linalg.norm(measured - predicted) <= 1e-6 * np.linalg.norm(predicted)


@settings(max_examples=15, deadline=None)
@given(
    rows=st.lists(st.tuples(st.sampled_from([0.0, np.pi / 2, -np.pi / 2]) | ANGLES, LENGTHS, st.sampled_from([0.0, np.pi / 2]) | ANGLES, LENGTHS), min_size=2, max_size=7),
    mount=st.tuples(LENGTHS, LENGTHS, LENGTHS, ANGLES, ANGLES, ANGLES),
    seed=st.integers(min_value=0, max_value=2**32 - 1),
)
def test_urdf_export_of_any_dh_table_gives_the_same_model(tmp_path_factory, rows, mount, seed):
    """dh_to_urdf + Pinocchio's URDF parser against the DH build, for random tables (including
    the gimbal-locked Rx(pi/2) Rz(pi/2) rows of the paper) and random mounts."""
    data = {
        "name": "random_arm",
        "base": {"mass": 500.0, "inertia": [[50, 0, 0], [0, 60, 0], [0, 0, 70]]},
        "mount": {"position": list(mount[:3]), "rpy": list(mount[3:])},
        "links": [
            {"dh": {"alpha": alpha, "a": a, "theta_offset": offset, "d": d}, "mass": 2.0 + i,
             "com": [0.1 * i, -0.05, 0.2], "inertia": [[0.3, 0.01, 0.0], [0.01, 0.2, 0.02], [0.0, 0.02, 0.1]]}
            for i, (alpha, a, offset, d) in enumerate(rows)
        ],
    }
    dh_robot = robot_from_dict(data)
    path = tmp_path_factory.mktemp("urdf") / "random_arm.urdf"
    path.write_text(dh_to_urdf(dh_robot))
    urdf_robot = robot_from_dict({"name": "random_arm_urdf", "urdf": str(path)})
    dh_model, urdf_model = FreeFloatingModel(dh_robot), FreeFloatingModel(urdf_robot)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, len(rows))
    quat = rng.normal(size=4)
    dh = dh_model.kinematics(dh_model.configuration(q, [0.3, -0.2, 0.1], quat))
    urdf = urdf_model.kinematics(urdf_model.configuration(q, [0.3, -0.2, 0.1], quat))
    assert np.allclose(urdf.ee_position, dh.ee_position, atol=1e-9)
    assert np.allclose(urdf.ee_rotation, dh.ee_rotation, atol=1e-9)
    assert np.allclose(urdf.generalized_jacobian, dh.generalized_jacobian, atol=1e-9)
    assert np.allclose(urdf.mass_matrix, dh.mass_matrix, atol=1e-8 * np.abs(dh.mass_matrix).max())


def test_urdf_limits_are_read_from_each_joint_limit_element(tmp_path):
    robot = load_robot(write_urdf(tmp_path))
    limits = robot.limits
    assert limits.position_lower == (-3.0, -0.5) and limits.position_upper == (3.0, 0.5)
    assert limits.velocity == (1.0, 1.0) and limits.torque == (10.0, 10.0)
    assert limits.acceleration == (math.inf, math.inf)  # URDF has no acceleration limit


def test_urdf_without_limit_attributes_means_no_limit_of_that_kind(tmp_path):
    body = TWO_LINK_URDF.replace('<limit lower="-3" upper="3" effort="10" velocity="1"/>', '<limit effort="0" velocity="0"/>')
    body = body.replace('<limit lower="-0.5" upper="0.5" effort="10" velocity="1"/>', "")
    limits = load_robot(write_urdf(tmp_path, body=body)).limits
    assert limits.position_lower == (-math.inf, -math.inf) and limits.position_upper == (math.inf, math.inf)
    assert limits.velocity == (math.inf, math.inf) and limits.torque == (math.inf, math.inf)


def test_urdf_limit_with_lower_above_upper_is_rejected(tmp_path):
    body = TWO_LINK_URDF.replace('lower="-3" upper="3"', 'lower="3" upper="-3"')
    with pytest.raises(RobotDescriptionError, match="two_link.urdf.*position_lower"):
        load_robot(write_urdf(tmp_path, body=body)).limits


def test_paper_arm_limits_are_the_documented_defaults_and_survive_the_urdf_export():
    limits = paper_arm().limits
    assert limits.position_lower == pytest.approx([-np.deg2rad(300.0)] * 7)
    assert limits.position_upper == pytest.approx([np.deg2rad(300.0)] * 7)
    assert limits.velocity == pytest.approx([np.deg2rad(10.0)] * 7)
    assert builtin_robot("paper_arm_urdf").limits == limits


def _dh_with_limits(table: str) -> dict:
    data = {
        "name": "one", "base": {"mass": 10.0, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
        "links": [{"dh": {"alpha": 0, "a": 0, "theta_offset": 0, "d": 1}, "mass": 1.0,
                   "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}],
    }
    import tomllib

    data["links"][0]["limits"] = tomllib.loads(f"limits = {table}")["limits"]
    return data


def test_dh_link_limits_table_with_every_kind():
    robot = robot_from_dict(_dh_with_limits(
        "{ position_lower = -1.0, position_upper = 2.0, velocity = 0.1, acceleration = 0.5, torque = 40.0 }"))
    limits = robot.limits
    assert (limits.position_lower, limits.position_upper, limits.velocity, limits.acceleration, limits.torque) == (
        (-1.0,), (2.0,), (0.1,), (0.5,), (40.0,))


@pytest.mark.parametrize(("table", "words"), [
    ("{ velocity = 0.0 }", "velocity.*> 0"),
    ("{ position_lower = 1.0, position_upper = -1.0 }", "must not exceed"),
    ("{ speed = 1.0 }", "unknown key 'speed'"),
    ('{ torque = "much" }', "torque must be a number"),
])
def test_bad_dh_limits_are_rejected_naming_the_key(table, words):
    with pytest.raises(RobotDescriptionError, match=words):
        robot_from_dict(_dh_with_limits(table))


def test_the_paper_arms_defaults_are_the_papers_manoeuvre():
    from solvers.simulation import Scenario

    for name in ("paper_arm", "paper_arm_urdf"):
        robot = builtin_robot(name)
        assert robot.scenario_defaults["q0"] == pytest.approx(Scenario().q0, abs=1e-15)
        assert robot.scenario_defaults["target_pose"] == Scenario().target_pose
        assert Scenario.for_robot(robot) == Scenario()


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d.update(joints=["joint1"]), "unknown key 'joints'"),
    (lambda d: d["base"].update(mas=3.0), "base: unknown key 'mas'"),
    (lambda d: d["links"][0].update(masss=3.0), r"links\[0\]: unknown key 'masss'"),
    (lambda d: d["links"][0]["dh"].update(alpha2=0.0), r"links\[0\]\.dh: unknown key 'alpha2'"),
    (lambda d: d["defaults"].update(target=[0.0] * 6), "defaults: unknown key 'target'"),
])
def test_unknown_keys_in_a_dh_file_are_errors(mutate, message):
    data = paper_table()
    mutate(data)
    with pytest.raises(RobotDescriptionError, match=message):
        robot_from_dict(data)


def test_a_prismatic_arm_joint_is_named_so_and_its_run_says_so(tmp_path):
    from solvers.parameters import resolver_spec
    from solvers.simulation import Scenario, simulate

    robot = load_robot(write_urdf(tmp_path))
    assert robot.joint_types == ("revolute", "prismatic") and robot.stribeck_velocity == 0.0035
    model = FreeFloatingModel(robot)
    start = model.end_effector_pose(model.configuration([0.3, 0.1])).translation
    scenario = Scenario.for_robot(robot, {"q0": [0.3, 0.1], "target_pose": [*(start + [0.0, 0.0, 0.05]), 0.0, 0.0, 0.0],
                                          "task": "position", "duration": 2.0})
    result = simulate(model, scenario, resolver_spec("pinv").build())
    assert result.to_json_dict()["joint_types"] == ["revolute", "prismatic"]
