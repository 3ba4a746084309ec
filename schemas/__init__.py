"""Wire format of the stribeck HTTP API: pydantic v2 models, the one source of the OpenAPI document.

Units are SI throughout (rad, rad/s, m, N m); the end-effector twist is ``[v; omega]`` in the
inertial frame. Models validate shape, finiteness and ranges; they hold no other logic and call no
numerics. Vector lengths that depend on the robot are checked against :mod:`schemas.catalog`.
"""
