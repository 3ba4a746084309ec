"""The one error a robot description raises: what is wrong, naming the key, joint or file."""


class RobotDescriptionError(ValueError):
    """A robot description is malformed (missing key, wrong shape, non-physical inertia)."""
