"""The stribeck HTTP service: FastAPI routes over :mod:`solvers`, wire format from :mod:`schemas`.

Nothing here does numerics; routes validate (through the schemas), call one solver function and
shape the response.
"""
