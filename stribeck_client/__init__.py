"""A typed Python client of the stribeck HTTP API, for ground-station scripts.

    from stribeck_client import Client

    with Client("http://127.0.0.1:8000", api_key=None) as client:
        answer = client.resolve(resolver="qp", q=q, dq=dq, twist=twist)   # schemas.resolve.ResolveResponse
        job = client.submit_compare(resolvers=[{"resolver": "pinv"}, {"resolver": "qp"}])
        compare = client.wait_job(job)                                     # schemas.simulation.CompareResponse

:class:`AsyncClient` has the same methods, awaited. Requests are wire models of :mod:`schemas` or
their dicts; answers are wire models; every failure raises :class:`StribeckError` with the
server's problem details. The package needs httpx and the wire models only: not the solvers, not
the server.
"""

from ._calls import Retry
from .client import AsyncClient, Client
from .errors import StribeckError

__all__ = ["AsyncClient", "Client", "Retry", "StribeckError"]
