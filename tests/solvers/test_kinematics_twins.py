"""The compiled kinematics (solvers._kinematics, Pinocchio's C++ API) against their Python
references (Pinocchio's Python API and numpy), on the same arguments:

    solvers.model.reference_kinematics      Workspace.kinematics (and step_kinematics,
                                            generalized_jacobian, base_jacobian: parts of it)
    pinocchio.integrate(model, q, v h)      FloatingModel.integrate (FreeFloatingModel.integrate)
    solvers.model.momentum_velocity         solvers._native.momentum_velocity
    solvers.simulation.trajectory.commanded_twist   solvers._kinematics.commanded_twist

on DH and URDF robots: the paper's arm, a mounted planar DH arm, the Panda (mounted base, fingers
locked), the UR5, the Kinova (continuous joints: nq != nv), the Panda with a prismatic finger as
an arm joint and the Panda with joint 7 locked. Pinocchio's algorithms are the same library code
on both sides and eq. 4 the same kernel, so the kinematics agree to the last bit here; the bounds
below (1e-13 relative) leave room for another machine's numpy.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from solvers import _kinematics, _native
from solvers.model import FreeFloatingModel, momentum_velocity, reference_kinematics
from solvers.robot import load_robot, robot_from_dict
from solvers.simulation.trajectory import commanded_twist

REPO = Path(__file__).resolve().parents[2]
ROBOTS = REPO / "tests" / "robots"
TOLERANCE = 1e-13
ROBOT_NAMES = ["paper", "planar_mounted", "panda", "ur5", "kinova", "panda_finger", "panda_locked"]


def planar_mounted():
    return robot_from_dict({
        "name": "planar3",
        "base": {"mass": 100.0, "inertia": [[10, 0, 0], [0, 10, 0], [0, 0, 10]]},
        "mount": {"position": [0.3, -0.2, 0.5], "rpy": [0.1, -0.4, 0.7]},
        "links": [
            {"dh": {"alpha": alpha, "a": a, "theta_offset": 0.2, "d": 0.1}, "mass": 1.0, "com": [0.5, 0, 0],
             "inertia": [[0.01, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]}
            for alpha, a in ((0.0, 0.0), (1.2, 1.0), (-0.5, 1.0))
        ],
    })


def panda_variant(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\nurdf = "{ROBOTS / "panda.urdf"}"\n' + textwrap.dedent(body))
    return path


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """name -> FreeFloatingModel, one of each kind of robot the loader builds."""
    tmp = tmp_path_factory.mktemp("robots")
    finger = panda_variant(tmp, "panda_finger", """\
        end_effector = "panda_leftfinger"
        stribeck_velocity = [0.0035, 0.0035, 0.0035, 0.0035, 0.0035, 0.0035, 0.0035, 0.002]
        [base]
        mass = 500.0
        inertia = [[80.0, 0.0, 0.0], [0.0, 80.0, 0.0], [0.0, 0.0, 60.0]]
        """)
    locked = panda_variant(tmp, "panda_locked", """\
        end_effector = "panda_hand"
        joints = ["panda_joint1", "panda_joint2", "panda_joint3", "panda_joint4", "panda_joint5", "panda_joint6"]
        [locked]
        panda_joint7 = 0.5
        """)
    descriptions = {
        "paper": None,
        "planar_mounted": planar_mounted(),
        "panda": load_robot(ROBOTS / "panda.toml"),
        "ur5": load_robot(ROBOTS / "ur5.toml"),
        "kinova": load_robot(ROBOTS / "kinova.toml"),
        "panda_finger": load_robot(finger),
        "panda_locked": load_robot(locked),
    }
    return {name: FreeFloatingModel(robot) for name, robot in descriptions.items()}


def random_configuration(model: FreeFloatingModel, rng) -> np.ndarray:
    """Any configuration: Pinocchio's random joint values (within finite limits, cos/sin pairs
    for continuous joints), a random base position and attitude."""
    q_full = pin.randomConfiguration(model.model, -np.pi * np.ones(model.model.nq), np.pi * np.ones(model.model.nq))
    q_full[:3] = rng.normal(size=3) * 3.0
    quat = rng.normal(size=4)
    q_full[3:7] = quat / np.linalg.norm(quat)
    return q_full


def assert_close(got: np.ndarray, expected: np.ndarray) -> None:
    assert got.shape == expected.shape and got.flags["C_CONTIGUOUS"]
    scale = max(np.abs(expected).max(), 1.0)
    assert np.abs(got - expected).max() <= TOLERANCE * scale


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_compiled_kinematics_equal_the_pinocchio_python_reference(robots, name, rng):
    model = robots[name]
    for _ in range(20):
        q_full = random_configuration(model, rng)
        reference = reference_kinematics(model, q_full)
        for got, expected in zip(model._workspace().kinematics(q_full), reference):
            assert_close(got, expected)
        position, rotation, generalized, fixed_base, base, mass = reference
        kin = model.kinematics(q_full)
        for got, expected in ((kin.ee_position, position), (kin.ee_rotation, rotation),
                              (kin.generalized_jacobian, generalized), (kin.fixed_base_jacobian, fixed_base),
                              (kin.base_jacobian, base), (kin.mass_matrix, mass)):
            assert_close(got, expected)
        for got, expected in zip(model.step_kinematics(q_full), (position, rotation, generalized, base)):
            assert_close(got, expected)
        assert_close(model.generalized_jacobian(q_full), generalized)
        assert_close(model.base_jacobian(q_full), base)


@pytest.mark.parametrize("name", ["paper", "kinova", "panda_finger"])
def test_integrate_twin_equals_pinocchio_integrate(robots, name, rng):
    model = robots[name]
    for period in (1e-3, 0.1, 1.0):
        for _ in range(10):
            q_full = random_configuration(model, rng)
            velocity = rng.normal(size=model.model.nv)
            assert_close(model.integrate(q_full, velocity, period), pin.integrate(model.model, q_full, velocity * period))


def test_momentum_velocity_twin_equals_the_reference(rng):
    for joints in (1, 6, 7, 8):
        for _ in range(20):
            base_jacobian, dq = rng.normal(size=(6, joints)), rng.normal(size=joints)
            assert_close(_native.momentum_velocity(base_jacobian, dq), momentum_velocity(base_jacobian, dq))


def test_commanded_twist_twin_equals_the_reference(rng):
    """Rotation errors of every size, up to a half turn (log3's branch at pi) and none at all."""
    angles = [0.0, 1e-9, 1e-4, 0.3, 2.0, np.pi - 1e-6, np.pi]
    for angle in angles:
        for _ in range(10):
            axis = rng.normal(size=3)
            rotation = pin.exp3(rng.normal(size=3))
            desired_rotation = pin.exp3(axis / np.linalg.norm(axis) * angle) @ rotation
            arguments = (rng.normal(size=3), desired_rotation, rng.normal(size=6), rng.normal(size=3), rotation, 2.5)
            got, expected = _kinematics.commanded_twist(*arguments), commanded_twist(*arguments)
            assert got.shape == (6,)
            assert np.abs(got - expected).max() <= 1e-12 * max(np.abs(expected).max(), 1.0)


def compiled_motion(model: FreeFloatingModel, q_full: np.ndarray, dq: np.ndarray, step: float) -> np.ndarray:
    """The kinematic plant's step on the compiled path alone: the zero-momentum velocity from the
    compiled J_bm, then the compiled Lie-group integration over ``step`` s (negative: backwards)."""
    velocity = _native.momentum_velocity(model.step_kinematics(q_full)[3], dq)
    return model.integrate(q_full, velocity, step)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_compiled_j_star_is_the_rate_of_the_compiled_free_floating_motion(robots, name, rng):
    """Physics, not parity: the end-effector pose moved along the compiled plant's motion changes
    at J* dq (central difference, dt = 1e-5: its truncation and rounding errors are far below the
    1e-6 bound)."""
    model, dt = robots[name], 1e-5
    for _ in range(5):
        q_full = random_configuration(model, rng)
        dq = rng.normal(size=model.dof)
        jacobian = model.step_kinematics(q_full)[2]
        (p_minus, r_minus, *_), (p_plus, r_plus, *_) = (
            model.step_kinematics(compiled_motion(model, q_full, dq, step)) for step in (-dt, dt))
        measured = np.concatenate([p_plus - p_minus, pin.log3(r_plus @ r_minus.T)]) / (2 * dt)
        predicted = jacobian @ dq
        assert np.linalg.norm(measured - predicted) <= 1e-6 * np.linalg.norm(predicted)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_the_compiled_plant_conserves_momentum_and_holds_the_centre_of_mass(robots, name, rng):
    """The velocity the compiled plant integrates has zero total momentum (Pinocchio's centroidal
    momentum, an algorithm neither path uses), at every sample of a short compiled run; so the
    centre of mass does not move, up to the first-order integration's O(h^2) per step (``travel``:
    the length of the configuration's path, in the free-flyer's tangent coordinates)."""
    model, h = robots[name], 1e-3
    data = model.model.createData()
    q_full = random_configuration(model, rng)
    com_start = pin.centerOfMass(model.model, data, q_full).copy()
    travel = 0.0
    for _ in range(50):
        dq = rng.normal(size=model.dof) * 0.5
        velocity = _native.momentum_velocity(model.step_kinematics(q_full)[3], dq)
        momentum = pin.computeCentroidalMomentum(model.model, data, q_full, velocity).vector
        scale = np.linalg.norm(pin.crba(model.model, data, q_full)) * np.linalg.norm(dq)
        assert np.linalg.norm(momentum) <= 1e-12 * scale
        q_before = q_full
        q_full = model.integrate(q_full, velocity, h)
        travel += np.linalg.norm(pin.difference(model.model, q_before, q_full))
    com_drift = np.linalg.norm(pin.centerOfMass(model.model, data, q_full) - com_start)
    # A plant that ignored the base's reaction would move the centre of mass by the order of the
    # travel itself (metres per radian of the arm); the zero-momentum one by h times it (0.2e-3 to
    # 1.8e-2 times here).
    assert com_drift <= 0.1 * h * travel


def test_bad_arguments_name_themselves(paper_model):
    workspace = paper_model._workspace()
    for call in (workspace.step_kinematics, workspace.kinematics, workspace.generalized_jacobian,
                 workspace.base_jacobian):
        with pytest.raises(ValueError, match="q_full"):
            call(np.zeros(13))
    with pytest.raises(ValueError, match="velocity"):
        paper_model.integrate(paper_model.configuration(np.zeros(7)), np.zeros(12), 0.1)
    with pytest.raises(ValueError, match="dq"):
        _native.momentum_velocity(np.zeros((6, 7)), np.zeros(6))
    with pytest.raises(ValueError, match="rotation"):
        _kinematics.commanded_twist(np.zeros(3), np.eye(3), np.zeros(6), np.zeros(3), np.eye(2), 1.0)


def test_a_non_finite_configuration_fails_alike(paper_model):
    q_full = paper_model.configuration(np.zeros(7))
    q_full[9] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        reference_kinematics(paper_model, q_full)
    with pytest.raises(np.linalg.LinAlgError):
        paper_model.step_kinematics(q_full)
    with pytest.raises(np.linalg.LinAlgError):
        paper_model.base_jacobian(q_full)


def test_the_compiled_model_refuses_what_is_not_a_free_floating_arm(paper_model):
    with pytest.raises(ValueError, match="serialized"):
        _kinematics.FloatingModel("not an archive", 0)
    with pytest.raises(ValueError, match="end_effector"):
        _kinematics.FloatingModel(paper_model.model.saveToString(), paper_model.model.nframes)
    fixed = pin.Model()
    joint = fixed.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    fixed.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(ValueError, match="free-flyer"):
        _kinematics.FloatingModel(fixed.saveToString(), 0)


def test_each_thread_computes_with_its_own_workspace(paper_model, rng):
    """Threads that step the same model at once get each their own workspace and the answers a
    single thread gets."""
    states = [random_configuration(paper_model, rng) for _ in range(40)]
    expected = [reference_kinematics(paper_model, q_full)[2] for q_full in states]
    workspaces, failures = [], []

    def run(offset: int):
        workspaces.append(paper_model._workspace())
        for i in range(300):
            k = (i + offset) % len(states)
            if not np.array_equal(paper_model.generalized_jacobian(states[k]), expected[k]):
                failures.append(k)

    threads = [threading.Thread(target=run, args=(offset,)) for offset in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert failures == []
    assert len({id(workspace) for workspace in workspaces}) == 4
    assert paper_model._workspace() is paper_model._workspace()


def test_the_compiled_module_is_built_against_the_installed_pinocchio():
    assert _kinematics.PINOCCHIO_VERSION == pin.__version__


@pytest.mark.parametrize("module", ["solvers.simulation", "solvers.model", "service.app"])
def test_a_fresh_interpreter_loads_the_compiled_kinematics_through_any_entry_point(module):
    """solvers.model imports pinocchio before solvers._kinematics, whose libraries it loads: any
    first import that reaches the kinematics works."""
    script = f"import {module}; from solvers.model import FreeFloatingModel; print(FreeFloatingModel().dof)"
    out = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "7"
