"""Names the schemas state as literals so that they import no solvers (the client package needs
the wire models without the numerics): they must be the solvers' own."""

from schemas import catalog
from schemas import simulation as wire
from solvers.friction import FRICTION_MODES
from solvers.robot import DEFAULT_ROBOT


def test_friction_modes_and_default_robot_match_the_solvers():
    assert wire.FRICTION_MODES == tuple(FRICTION_MODES)
    assert catalog.DEFAULT_ROBOT == DEFAULT_ROBOT
