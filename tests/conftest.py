import os
import tempfile

import numpy as np
import pinocchio as pin
import pytest

from solvers.model import FreeFloatingModel
from solvers.resolvers import make_resolver
from solvers.robot import PAPER_STRIBECK_VELOCITY
from solvers.simulation import Scenario, simulate

PAPER_Q0 = np.deg2rad([-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0])
#: A configuration where J* of the paper arm is singular (sigma_min ~ 3e-9 at these rounded values),
#: found by minimising sigma_min with Nelder-Mead.
SINGULAR_Q = np.array([1.15175725, 1.03470624, 1.09064226, -0.67936037, -1.26853332, 1.5708113, 0.16581208])
VS = PAPER_STRIBECK_VELOCITY

# Sweeps keep their jobs in STRIBECK_DATA_DIR: every app and server the tests start (subprocesses
# inherit this) uses a fresh directory, never the user's own, so no test resumes another's sweeps.
os.environ["STRIBECK_DATA_DIR"] = tempfile.mkdtemp(prefix="stribeck-test-data-")
# Sweeps a fuzzer or load test posts stay small (~50 paper runs at most) and local (no Ray
# instance inside a test server); the sweep tests set their own limits.
os.environ["STRIBECK_MAX_SWEEP_RUNS"] = "500"
os.environ["STRIBECK_MAX_SWEEP_CONTROL_STEPS"] = "20000"
os.environ["STRIBECK_SWEEP_ENGINES"] = "local"

_SHARED_MODEL = None


def shared_paper_model() -> FreeFloatingModel:
    """One paper-arm model per test process (for hypothesis tests, which cannot take fixtures
    that pytest resets per example)."""
    global _SHARED_MODEL
    if _SHARED_MODEL is None:
        _SHARED_MODEL = FreeFloatingModel()
    return _SHARED_MODEL


@pytest.fixture(scope="session")
def paper_model() -> FreeFloatingModel:
    return shared_paper_model()


@pytest.fixture(scope="session")
def default_runs(paper_model):
    """The paper's default scenario (40 s at 10 Hz, 401 samples) with pinv and gpm, run once."""
    return {name: simulate(paper_model, Scenario(), make_resolver(name)) for name in ("pinv", "gpm")}


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


def random_arm_state(rng: np.random.Generator, speed: float = 10.0):
    """(J*, twist, dq_now) at a random configuration and base attitude of the paper arm.

    ``speed`` scales the twist and the current joint rates in units of v_s, so both sides of the
    Stribeck band occur.
    """
    model = shared_paper_model()
    quat = rng.normal(size=4)
    q_full = model.configuration(rng.uniform(-np.pi, np.pi, 7), rng.normal(size=3), quat)
    jac = model.generalized_jacobian(q_full)
    twist = rng.normal(size=6) * speed * VS
    dq_now = rng.normal(size=7) * speed * VS
    return jac, twist, dq_now


def measured_end_effector_twist(model: FreeFloatingModel, q_full, dq, dt: float) -> np.ndarray:
    """[v; omega] of the end effector, inertial frame, by a central difference of its pose along
    the momentum-conserving motion (joint rates ``dq``, base from J_bm), integrated by Pinocchio."""
    v = model.full_velocity(q_full, dq)
    plus = model.end_effector_pose(pin.integrate(model.model, q_full, v * dt))
    minus = model.end_effector_pose(pin.integrate(model.model, q_full, -v * dt))
    return np.concatenate([
        (plus.translation - minus.translation) / (2 * dt),
        pin.log3(plus.rotation @ minus.rotation.T) / (2 * dt),
    ])
