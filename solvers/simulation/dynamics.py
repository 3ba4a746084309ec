"""Joint torques along a resolved motion, from the free-floating dynamics (eq. 7).

In orbit (no gravity, no external wrench) the floating-base equations of motion are

    M(q) [a_b; theta_ddot] + c(q, v) = [0; tau - T_f],                                   (eq. 7)

with the base block unactuated. Given the joint accelerations of the control steps, the base rows
fix the base acceleration and the joint rows give the drive torque:

    a_b = -M_bb^{-1} (M_bm theta_ddot + c_b),
    tau = M_mb a_b + M_mm theta_ddot + c_m + T_f,

where ``c = rnea(q, v, 0)`` holds the Coriolis and centrifugal terms (``C`` of eq. 7 once the base
is eliminated). Both ``M`` (crba) and ``[M_bm theta_ddot + c_b; M_mm theta_ddot + c_m]`` (one rnea
call with ``a = [0; theta_ddot]``) come from Pinocchio on a copy of the model with zero gravity,
built once per :class:`~solvers.model.FreeFloatingModel` and reused.
"""

from __future__ import annotations

import threading
import weakref

import numpy as np
import pinocchio as pin

from ..model import FreeFloatingModel

#: samples per batched linear solve: bounds the (chunk, 6+n, 6+n) scratch to a few MB.
CHUNK = 2048


class OrbitalDynamics:
    """Zero-gravity copy of a free-floating model with per-thread ``Data``."""

    def __init__(self, model: FreeFloatingModel):
        self.model = pin.Model(model.model)
        self.model.gravity = pin.Motion.Zero()  # in orbit: the whole system is in free fall
        self.dof = model.dof
        self._local = threading.local()

    @property
    def data(self) -> pin.Data:
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = self.model.createData()
        return data

    def joint_torques(
        self, q_full: np.ndarray, v_full: np.ndarray, ddq: np.ndarray, friction: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Drive torques tau (N, n) and base accelerations a_b (N, 6, base frame) per sample.

        ``q_full`` (N, 7+n) and ``v_full`` (N, 6+n) are Pinocchio configurations and velocities
        (base twist in the base frame), ``ddq`` (N, n) the joint accelerations and ``friction``
        (N, n) the friction torques T_f that the drives also overcome.
        """
        samples, n = ddq.shape
        tau = np.empty((samples, n))
        base_acc = np.empty((samples, 6))
        acc = np.zeros(6 + n)
        data = self.data
        for begin in range(0, samples, CHUNK):
            end = min(begin + CHUNK, samples)
            mass = np.empty((end - begin, 6 + n, 6 + n))
            bias = np.empty((end - begin, 6 + n))
            for i, k in enumerate(range(begin, end)):
                acc[6:] = ddq[k]
                mass[i] = pin.crba(self.model, data, q_full[k])
                bias[i] = pin.rnea(self.model, data, q_full[k], v_full[k], acc)
            # Only the base block rows are read: M_bb and M_bm (M_mb = M_bm^T). Pinocchio >= 3's crba
            # fills the whole symmetric matrix (tests/solvers/test_model.py checks it).
            m_bm = mass[:, :6, 6:]
            a_b = -np.linalg.solve(mass[:, :6, :6], bias[:, :6, None])[..., 0]
            base_acc[begin:end] = a_b
            tau[begin:end] = bias[:, 6:] + np.einsum("kbm,kb->km", m_bm, a_b) + friction[begin:end]
        return tau, base_acc

    def generalized_forces(self, q_full: np.ndarray, v_full: np.ndarray, a_full: np.ndarray) -> np.ndarray:
        """M(q) a + c(q, v) (6+n,) at one state, zero gravity: the left side of eq. 7."""
        return pin.rnea(self.model, self.data, q_full, v_full, a_full).copy()


_CACHE: "weakref.WeakKeyDictionary[FreeFloatingModel, OrbitalDynamics]" = weakref.WeakKeyDictionary()
_CACHE_LOCK = threading.Lock()


def orbital_dynamics(model: FreeFloatingModel) -> OrbitalDynamics:
    """The zero-gravity dynamics of ``model``, built on first use and then reused."""
    with _CACHE_LOCK:
        dynamics = _CACHE.get(model)
        if dynamics is None:
            dynamics = _CACHE[model] = OrbitalDynamics(model)
        return dynamics
