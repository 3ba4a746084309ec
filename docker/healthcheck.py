"""Container health check: the compiled solver stack loads and the service answers /healthz.

Run by the image's HEALTHCHECK. Importing the compiled modules first means a shared library
missing from the image (Pinocchio and ProxSuite need libgomp1/libquadmath0 on slim Debian)
turns the container unhealthy at once instead of failing the first /v1/resolve request.
Exit status 0 = healthy, 1 = unhealthy (the Docker/podman HEALTHCHECK convention).
"""

import sys
import urllib.request

# The image always serves on this port (its CMD); the host side is chosen with -p.
HEALTH_URL = "http://127.0.0.1:8000/healthz"
TIMEOUT_S = 3.0


def main() -> int:
    try:
        import daqp  # noqa: F401  (compiled QP backend)
        import solvers._native  # noqa: F401  (the project's own compiled kernel)
        import solvers.model  # noqa: F401  (pinocchio, then the project's compiled kinematics linked to it)
        import osqp  # noqa: F401  (compiled QP backend)
        import pinocchio  # noqa: F401  (needs libgomp1)
        import proxsuite  # noqa: F401  (needs libquadmath0 / libgomp1)

        with urllib.request.urlopen(HEALTH_URL, timeout=TIMEOUT_S) as response:
            if response.status != 200:
                print(f"unhealthy: /healthz answered {response.status}", file=sys.stderr)
                return 1
    except Exception as error:  # any failure at all means "not healthy"
        print(f"unhealthy: {type(error).__name__}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
