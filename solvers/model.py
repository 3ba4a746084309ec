"""The free-floating manipulator as a Pinocchio model, and its generalized Jacobian (eqs. 2-4).

The floating base is Pinocchio's free-flyer joint: configuration ``[p_b (3), quat_b xyzw (4), theta (n)]``
and velocity ``[v_b, omega_b, theta_dot]`` with the base twist in the **base (LOCAL) frame**. The
end-effector Jacobian is taken in ``LOCAL_WORLD_ALIGNED``, so twists ``x_dot_e = [v; omega]`` are the
end-effector frame origin's linear velocity and the angular velocity, both in inertial axes.

With zero initial momentum and no external wrench, the base rows of the floating-base mass matrix
give (eq. 3)

    H_b x_dot_b + H_bm theta_dot = 0   =>   x_dot_b = J_bm theta_dot,   J_bm = -H_b^{-1} H_bm,

and substituting into eq. 2, ``x_dot_e = J_b x_dot_b + J_m theta_dot``, gives the generalized Jacobian

    J* = J_m - J_b H_b^{-1} H_bm                                       (eq. 4)

``H_b``, ``H_bm`` (rows of ``M`` from ``crba``) and ``J_b`` (the free-flyer columns of the frame
Jacobian) all use the same base-LOCAL coordinates of the base twist, so the product is consistent.

The per-step quantities are computed by one compiled call each (``solvers._kinematics``, on
Pinocchio's C++ API: the same crba and frame Jacobian, and eq. 4 by the kernel of
``solvers._native.generalized_jacobian``). :func:`reference_kinematics` computes them through
Pinocchio's Python API: the tests' reference (tests/solvers/test_kinematics_twins.py), not a second
product path.

Build one :class:`FreeFloatingModel` per robot and reuse it: the compiled model is built once from
it, and its workspaces (and Pinocchio ``Data``) are kept per thread, never rebuilt per call.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

# After pinocchio: solvers._kinematics links against the libraries `import pinocchio` loads
# (libpinocchio_default, libboost_serialization), which the loader then reuses by soname.
from . import _kinematics, _native
from .linalg import pseudoinverse, vector_norm
from .robot import (
    RobotDescription,
    RobotDescriptionError,
    dh_placement,
    paper_arm,
    rpy_matrix,
    urdf_model_xml,
)

if _kinematics.PINOCCHIO_VERSION != pin.__version__:
    raise ImportError(
        f"solvers._kinematics was compiled against Pinocchio {_kinematics.PINOCCHIO_VERSION} but Pinocchio "
        f"{pin.__version__} is installed: reinstall stribeck (make venv, or pip install -e .) to rebuild it"
    )

IDENTITY_QUATERNION_XYZW = np.array([0.0, 0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Kinematics:
    """Kinematic quantities of one state, all as numpy arrays.

    Attributes:
        ee_position: end-effector origin in the inertial frame, m (3,).
        ee_rotation: end-effector orientation, rotation matrix inertial <- EE (3, 3).
        generalized_jacobian: J* (6, n), rows [v; omega] in inertial axes per joint rate (eq. 4).
        fixed_base_jacobian: J_m (6, n), same rows, base held still.
        base_jacobian: J_bm (6, n), base twist [v_b; omega_b] in the **base frame** per joint rate.
        mass_matrix: floating-base M (6+n, 6+n), base block in base-frame coordinates.
    """

    ee_position: np.ndarray
    ee_rotation: np.ndarray
    generalized_jacobian: np.ndarray
    fixed_base_jacobian: np.ndarray
    base_jacobian: np.ndarray
    mass_matrix: np.ndarray

    @property
    def singular_values(self) -> np.ndarray:
        """Singular values of J*, descending: the SVD the resolvers use (:mod:`solvers.linalg`)."""
        return pseudoinverse(self.generalized_jacobian).singular_values

    @property
    def sigma_min(self) -> float:
        """Smallest singular value of J*: how far the arm is from a singular configuration (0 at one)."""
        return float(self.singular_values[-1])

    @property
    def manipulability(self) -> float:
        """Yoshikawa's measure of J*, sqrt(det(J* J*^T)): the product of its singular values."""
        return float(np.prod(self.singular_values))


def _inertia(body) -> pin.Inertia:
    return pin.Inertia(body.mass, np.asarray(body.com, dtype=float), np.asarray(body.inertia, dtype=float))


#: Name of the free-flyer joint of a URDF robot mounted on a ``[base]`` body.
MOUNTED_BASE_JOINT = "spacecraft_base"


def _build_from_urdf(robot: RobotDescription) -> tuple[pin.Model, int]:
    """The URDF as a free-floating model of its arm joints (``robot.arm_joints``).

    Every other movable joint is locked at ``robot.locked`` (default neutral) by Pinocchio's
    ``buildReducedModel``, which welds the bodies it moves to their parent at that value. With a
    ``robot.base``, the reduced (fixed-root) URDF model is appended to a free-flyer base body at
    the mount pose (``appendModel``; the root link's inertia joins the base body); without one, the
    URDF's root link is the free-flyer's body.
    """
    if not Path(robot.urdf_path).is_file():
        raise RobotDescriptionError(f"URDF file of {robot.name!r} not found: {robot.urdf_path}")
    xml = urdf_model_xml(robot.urdf_path)
    floating = robot.base is None
    try:
        model = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer()) if floating else pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError, OSError) as exc:
        raise RobotDescriptionError(f"cannot load URDF {robot.name!r} ({robot.urdf_path}): {exc}") from None
    arm = robot.arm_joints
    first = 2 if floating else 1
    locked_values = dict(robot.locked)
    reference = pin.neutral(model)
    to_lock = []
    for joint_id in range(first, model.njoints):
        name = model.names[joint_id]
        if name in arm:
            continue
        to_lock.append(joint_id)
        if name in locked_values:
            reference[model.idx_qs[joint_id]] = locked_values[name]
    if to_lock:
        model = pin.buildReducedModel(model, to_lock, reference)
    if not floating:
        spacecraft = pin.Model()
        spacecraft.name = robot.name
        base = spacecraft.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), MOUNTED_BASE_JOINT)
        spacecraft.appendBodyToJoint(base, _inertia(robot.base), pin.SE3.Identity())
        frame = spacecraft.addBodyFrame(MOUNTED_BASE_JOINT, base, pin.SE3.Identity(), 0)
        mount = pin.SE3(rpy_matrix(*robot.mount_rpy), np.asarray(robot.mount_position, dtype=float))
        model = pin.appendModel(spacecraft, model, frame, mount)
    names = tuple(model.names[2:])
    if names != arm:
        raise RobotDescriptionError(
            f"URDF {robot.name!r}: list joints in the model's kinematic order: {', '.join(names)} (got {', '.join(arm)})"
        )
    if not model.inertias[1].mass > 0.0:
        raise RobotDescriptionError(
            f"URDF {robot.name!r}: the root link (the free-floating base) needs a positive mass, or give the robot a [base]"
        )
    if not model.existFrame(robot.end_effector):
        frames = sorted({f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)})
        raise RobotDescriptionError(
            f"URDF {robot.name!r} has no frame named {robot.end_effector!r}; links: {', '.join(frames)}"
        )
    return model, model.getFrameId(robot.end_effector)


def build_pinocchio_model(robot: RobotDescription) -> tuple[pin.Model, int]:
    """Pinocchio model with a free-flyer root and the end-effector frame id.

    DH robots: joint i is placed at ``Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_offset_i) Tz(d_i)`` in
    joint i-1's frame (:func:`solvers.robot.dh_placement`), the mount pose pre-multiplying joint 1's;
    the end-effector frame is DH frame n with no tool offset.
    """
    if robot.urdf_path:
        return _build_from_urdf(robot)
    if robot.base is None or not robot.links:
        raise RobotDescriptionError("a DH robot needs a base body and at least one link")
    model = pin.Model()
    model.name = robot.name
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(base, _inertia(robot.base), pin.SE3.Identity())
    parent = base
    mount = pin.SE3(rpy_matrix(*robot.mount_rpy), np.asarray(robot.mount_position, dtype=float))
    for i, link in enumerate(robot.links):
        placement = pin.SE3(dh_placement(link.dh))
        if i == 0:
            placement = mount * placement
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, link.name)
        model.appendBodyToJoint(parent, _inertia(link.body), pin.SE3.Identity())
    ee = model.addFrame(pin.Frame(robot.end_effector, parent, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model, ee


class FreeFloatingModel:
    """A robot description built once into Pinocchio, with per-thread workspaces.

    The model crosses to the compiled kinematics once, as Pinocchio's serialization text
    (``pin.Model.saveToString``); each thread then gets its own compiled workspace (a C++
    ``pinocchio::Data``) and its own Python ``pin.Data`` (:attr:`data`), created on first use.

    Attributes:
        robot: the :class:`RobotDescription` it was built from.
        model: the Pinocchio model (free-flyer root joint, then the arm's 1-DOF joints).
        ee_frame_id: Pinocchio frame id of the end effector.
        dof: number of arm joints n.
        joint_names: arm joint names, in configuration order.
        limits: the arm's joint limits (:class:`~solvers.robot.JointLimits`), read once.
    """

    def __init__(self, robot: RobotDescription | None = None):
        self.robot = robot if robot is not None else paper_arm()
        self.model, self.ee_frame_id = build_pinocchio_model(self.robot)
        self.dof = self.model.nv - 6
        self.joint_names = tuple(self.model.names[2:])
        self.limits = self.robot.limits
        self._compiled = _kinematics.FloatingModel(self.model.saveToString(), self.ee_frame_id)
        self._local = threading.local()

    @property
    def data(self) -> pin.Data:
        """This thread's Pinocchio workspace (created on first use, then reused)."""
        return self._per_thread("data", self.model.createData)

    def _workspace(self) -> _kinematics.Workspace:
        """This thread's compiled workspace (created on first use, then reused)."""
        return self._per_thread("workspace", self._compiled.workspace)

    def _per_thread(self, name: str, create):
        """This thread's ``name`` workspace, made by ``create()`` on the thread's first use: a
        workspace is written by every call, so threads must not share one."""
        try:
            return getattr(self._local, name)
        except AttributeError:
            workspace = create()
            setattr(self._local, name, workspace)
            return workspace

    def configuration(
        self, q, base_position=None, base_orientation=None, *, base_orientation_xyzw=None
    ) -> np.ndarray:
        """Full configuration [p_b (m), quat_b (xyzw, normalised), q (rad)].

        ``base_orientation`` (alias ``base_orientation_xyzw``) is a unit quaternion x, y, z, w of the
        base in the inertial frame; it is normalised here, so any non-zero finite 4-vector is
        accepted. Defaults: base at the origin with identity attitude. Raises ``ValueError`` naming
        the argument when a length is wrong or the quaternion is zero or not finite.
        """
        if base_orientation is None:
            base_orientation = base_orientation_xyzw
        q_full = np.empty(self.model.nq)
        try:
            q_full[7:] = q
        except ValueError:
            raise ValueError(f"q must have {self.dof} joint angles, got shape {np.shape(q)}") from None
        if base_position is None:
            q_full[:3] = 0.0
        else:
            try:
                q_full[:3] = base_position
            except ValueError:
                raise ValueError(f"base_position must have 3 entries, got shape {np.shape(base_position)}") from None
        if base_orientation is None:
            q_full[3:7] = IDENTITY_QUATERNION_XYZW
        else:
            try:
                q_full[3:7] = base_orientation
            except ValueError:
                raise ValueError(
                    f"base_orientation must be a quaternion x, y, z, w (4 entries), got shape {np.shape(base_orientation)}"
                ) from None
            norm = vector_norm(q_full[3:7])
            if not (norm > 0.0 and np.isfinite(norm)):
                raise ValueError("base_orientation must be a non-zero finite quaternion x, y, z, w")
            q_full[3:7] /= norm
        return q_full

    def kinematics(self, q_full: np.ndarray) -> Kinematics:
        """End-effector pose, J*, J_m, J_bm and M at a full configuration (eqs. 2-4), one compiled call.

        Everything one state offers, as independent arrays; a loop that needs only the pose, J* and
        J_bm at every step uses :meth:`step_kinematics` instead. ``numpy.linalg.LinAlgError`` when
        H_b is not positive definite (a non-finite configuration).
        """
        position, rotation, generalized, fixed_base, base, mass = self._workspace().kinematics(q_full)
        return Kinematics(
            ee_position=position,
            ee_rotation=rotation,
            generalized_jacobian=generalized,
            fixed_base_jacobian=fixed_base,
            base_jacobian=base,
            mass_matrix=mass,
        )

    def step_kinematics(self, q_full: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ee_position (3,), ee_rotation (3, 3), J* (6, n), J_bm (6, n)) at ``q_full`` (eqs. 2-4).

        The per-step quantities of a simulation loop, with the meanings of :class:`Kinematics`'
        fields of the same names, and nothing else: no dataclass, no copy of J_m, no M. One compiled
        call (crba, the frame Jacobian in LOCAL_WORLD_ALIGNED, J* = J_m - J_b H_b^{-1} H_bm by a
        Cholesky solve of H_b); every array is fresh, so it stays valid after the next call.
        """
        return self._workspace().step_kinematics(q_full)

    def generalized_jacobian(self, q_full: np.ndarray) -> np.ndarray:
        """J* = J_m - J_b H_b^{-1} H_bm (6, n) at ``q_full`` (eq. 4)."""
        return self._workspace().generalized_jacobian(q_full)

    def base_jacobian(self, q_full: np.ndarray) -> np.ndarray:
        """J_bm = -H_b^{-1} H_bm (6, n): base twist [v_b; omega_b] in the base frame per joint rate
        (eq. 3; the base rows of M only, no frame Jacobian)."""
        return self._workspace().base_jacobian(q_full)

    def base_velocity(self, q_full: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Momentum-conserving base twist [v_b; omega_b] in the base frame (eq. 4, J_bm theta_dot)."""
        return self.base_jacobian(q_full) @ dq

    def full_velocity(self, q_full: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Generalized velocity [base twist (base frame); dq] with zero total momentum."""
        return _native.momentum_velocity(self.base_jacobian(q_full), dq)

    def integrate(self, q_full: np.ndarray, velocity: np.ndarray, period: float) -> np.ndarray:
        """The configuration after moving at the generalized ``velocity`` for ``period`` s: the
        Lie-group exponential of the free-flyer (Pinocchio's ``integrate(model, q, v h)``), a new array."""
        return self._compiled.integrate(q_full, velocity, period)

    def kinematic_loop(self, config: tuple, limits: np.ndarray, path, weights: np.ndarray,
                       gain: float) -> _kinematics.KinematicLoop:
        """A compiled control loop on this model's kinematic plant (:mod:`.simulation.compiled`):
        ``config`` the compiled step's tuple, ``limits`` the (3, n) kinematic rows, ``path`` the
        sampled (positions, rotations, feed-forward twists), ``weights`` the window weights, ``gain``
        the CLIK gain. A new loop (with its own workspace) per run."""
        positions, rotations, feed_forward = path
        return _kinematics.KinematicLoop(self._compiled, config, limits, positions, rotations, feed_forward, weights,
                                         gain)

    def end_effector_pose(self, q_full: np.ndarray) -> pin.SE3:
        """Pose of the end-effector frame in the inertial frame."""
        data = self.data
        pin.framesForwardKinematics(self.model, data, q_full)
        return data.oMf[self.ee_frame_id].copy()


def reference_kinematics(model: FreeFloatingModel, q_full: np.ndarray) -> tuple[np.ndarray, ...]:
    """(ee position, ee rotation, J*, J_m, J_bm, M) at ``q_full`` through Pinocchio's Python API (eqs. 2-4).

    crba fills the whole symmetric M (Pinocchio >= 3, checked in the tests); the frame Jacobian
    [J_b | J_m] is taken in LOCAL_WORLD_ALIGNED, which also places the end-effector frame; J* =
    J_m - J_b X with X = H_b^{-1} H_bm by a Cholesky solve of H_b (``_native.generalized_jacobian``)
    and J_bm = -X. The reference of ``solvers._kinematics.Workspace.kinematics`` (and of its
    ``step_kinematics``, ``generalized_jacobian`` and ``base_jacobian``, which return parts of it).
    """
    data = model.data
    mass = pin.crba(model.model, data, q_full)
    jac = pin.computeFrameJacobian(model.model, data, q_full, model.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    generalized, coupling = _native.generalized_jacobian(mass, jac)
    pose = data.oMf[model.ee_frame_id]
    return pose.translation.copy(), pose.rotation.copy(), generalized, jac[:, 6:].copy(), -coupling, mass


def momentum_velocity(base_jacobian: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """The generalized velocity [J_bm theta_dot; theta_dot] (6 + n) of zero total momentum (eq. 3):
    the base twist in the base frame, then the joint rates. The reference of
    ``solvers._native.momentum_velocity``."""
    return np.concatenate([base_jacobian @ dq, dq])
