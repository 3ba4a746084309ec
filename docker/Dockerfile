# Container image of the stribeck redundancy-resolution service.
#
# Build from the repository root:
#   docker build -f docker/Dockerfile -t stribeck .                      (Docker, anywhere)
#   docker/test-deploy.sh                                                 (podman, here)
# The default base is the public slim Python 3.11 image. Where no registry is reachable, pass a
# locally made Debian bookworm base (docker/base-image.sh) with --build-arg BASE_IMAGE=...;
# the stages below install Debian's python3 when the base has none.
#
# Runtime contract: `stribeck serve --host 0.0.0.0 --port 8000` as uid 10001, configured only
# through STRIBECK_* environment variables, no writes outside /tmp (read-only root works),
# SIGTERM -> uvicorn graceful shutdown, exit status 0.

ARG BASE_IMAGE=python:3.11-slim-bookworm

# ---------------------------------------------------------------- runtime-base
# What every stage starts from: a Python 3.11 interpreter and the two shared libraries the
# Pinocchio and ProxSuite wheels load but slim Debian lacks (libgomp1, libquadmath0).
FROM ${BASE_IMAGE} AS runtime-base
# Debian package versions are not pinned: bookworm's point releases replace them, and an
# exact pin would break the build on the next security update. Python packages are pinned.
# $packages is split into words on purpose (SC2086).
# hadolint ignore=DL3008,SC2086
# apt-get clean: the downloaded packages and apt's caches (84 MB) would otherwise stay in this
# layer, which the final image keeps.
RUN set -eux; \
    packages="libgomp1 libquadmath0"; \
    command -v python3 >/dev/null || packages="$packages python3"; \
    apt-get update; \
    apt-get install -y --no-install-recommends $packages; \
    apt-get clean; \
    rm -rf /var/lib/apt/lists/*; \
    python3 -c 'import sys; assert sys.version_info[:2] == (3, 11), sys.version'

# ---------------------------------------------------------------- dependencies
# A self-contained venv in /opt/venv with the pinned runtime dependencies only (pyproject.toml's
# `dependencies`: no extras, so no matplotlib or pyarrow; PNG and Parquet answer 501). It changes
# only when pyproject.toml or docker/constraints.txt do, so source edits rebuild in seconds.
FROM runtime-base AS dependencies
# binutils: strip, for docker/trim_venv.py (this stage only; the runtime stage copies the venv).
# Debian's python3 needs python3-venv (ensurepip) to make a venv; the python image has it.
# $packages is split into words on purpose (SC2086).
# hadolint ignore=DL3008,SC2086
RUN set -eux; \
    packages="binutils"; \
    python3 -c 'import ensurepip' 2>/dev/null || packages="$packages python3-venv"; \
    apt-get update; \
    apt-get install -y --no-install-recommends $packages; \
    rm -rf /var/lib/apt/lists/*; \
    python3 -m venv /opt/venv

# Package-index settings are build arguments (never literals, never in the final stage).
# PIP_FIND_LINKS must name something that exists inside the build (a URL, or a directory
# mounted into it); docker/test-deploy.sh drops a host-only path.
ARG PIP_INDEX_URL
ARG PIP_EXTRA_INDEX_URL
ARG PIP_TRUSTED_HOST
ARG PIP_FIND_LINKS
ENV PATH=/opt/venv/bin:$PATH \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_DEFAULT_TIMEOUT=180

WORKDIR /src
COPY docker/constraints.txt docker/check_pins.py docker/trim_venv.py docker/
COPY pyproject.toml ./

# The CA bundle arrives as a build secret when the host needs its own (it is never stored in a
# layer); without the secret pip uses the base image's certificates. setuptools and wheel stay
# in the venv: the project's own wheel is built with them, offline, below.
RUN --mount=type=secret,id=hostca \
    set -eu; \
    if [ -s /run/secrets/hostca ]; then export PIP_CERT=/run/secrets/hostca; fi; \
    pip install -c docker/constraints.txt pip setuptools wheel; \
    python -c 'import tomllib; print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"]))' \
        > /tmp/runtime-requirements.txt; \
    pip install -c docker/constraints.txt -r /tmp/runtime-requirements.txt; \
    python docker/check_pins.py docker/constraints.txt; \
    python docker/trim_venv.py /opt/venv; \
    python -m compileall -q /opt/venv

# ---------------------------------------------------------------- project wheel
# The project itself as a wheel, built offline with the pinned setuptools. It holds two compiled
# modules (solvers._native and solvers._kinematics, C++17: setup.py), so this stage, and only this
# one, gets g++ and the build inputs: pybind11 and cmeel-eigen (header-only), and libpinocchio and
# cmeel-boost (Pinocchio's and Boost's headers and libraries, which trim_venv.py removed from the
# venv's copies), pinned, installed beside the venv in /opt/build-headers, never into it. The
# runtime stage receives the wheel alone: solvers._kinematics runs against the venv's own
# libpinocchio_default and libboost_serialization (the same releases), loaded by `import pinocchio`.
FROM dependencies AS project-wheel
# Debian's python3 (the local base) ships without its C headers: python3-dev then; the python
# image has them. $packages is split into words on purpose (SC2086).
# hadolint ignore=DL3008,SC2086
RUN set -eux; \
    packages="g++"; \
    python3 -c 'import os, sysconfig; raise SystemExit(not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
        || packages="$packages python3-dev"; \
    apt-get update; \
    apt-get install -y --no-install-recommends $packages; \
    rm -rf /var/lib/apt/lists/*
ARG PIP_INDEX_URL
ARG PIP_EXTRA_INDEX_URL
ARG PIP_TRUSTED_HOST
ARG PIP_FIND_LINKS
RUN --mount=type=secret,id=hostca \
    set -eu; \
    if [ -s /run/secrets/hostca ]; then export PIP_CERT=/run/secrets/hostca; fi; \
    pip install --no-deps --target /opt/build-headers -c docker/constraints.txt pybind11 cmeel-eigen libpinocchio cmeel-boost
ENV PYTHONPATH=/opt/build-headers
COPY README.md setup.py ./
COPY solvers solvers
COPY schemas schemas
COPY service service
COPY stribeck_client stribeck_client
RUN pip wheel --no-deps --no-build-isolation --wheel-dir /wheels .
# The wheel installed (regular, not editable) into /opt/overlay, a tree that mirrors the venv's
# paths, so the runtime stage merges it into the pip-less venv with one COPY. pip check proves the
# pins consistent with the project (seen through PYTHONPATH); the bytecode names the venv's paths.
RUN set -eu; \
    site="$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"; \
    pip install --no-deps --no-index --no-compile --target "/opt/overlay$site" /wheels/*.whl; \
    mkdir -p /opt/overlay/opt/venv; \
    mv "/opt/overlay$site/bin" /opt/overlay/opt/venv/bin; \
    PYTHONPATH="/opt/overlay$site" pip check; \
    python -m compileall -q -d "$site" "/opt/overlay$site"

# ---------------------------------------------------------------- runtime-venv
# The dependencies' venv without the installers: pip, setuptools and wheel are build tools (the
# one runtime dependency that declares setuptools, osqp, needs it only to compile generated code).
FROM dependencies AS runtime-venv
RUN pip uninstall --yes --quiet wheel setuptools \
    && python -m pip uninstall --yes --quiet pip \
    && python -c 'import importlib.util as u, sys; sys.exit(any(u.find_spec(m) for m in ("pip", "setuptools", "wheel")))'

# ---------------------------------------------------------------- runtime
FROM runtime-base AS runtime
RUN useradd --uid 10001 --user-group --no-create-home \
        --home-dir /tmp --shell /usr/sbin/nologin stribeck
COPY --from=runtime-venv /opt/venv /opt/venv
COPY --from=project-wheel /opt/overlay/ /
COPY docker/healthcheck.py /opt/venv/share/stribeck/healthcheck.py

# HOME points into /tmp, the one writable place with a read-only root.
# Bytecode was compiled at build time; do not try to write it at run time.
# The graceful-shutdown limit (service default 30 s) sits below `docker stop`'s / `podman stop`'s
# default 10 s, so uvicorn finishes its own shutdown and exits 0 before the runtime's SIGKILL.
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    HOME=/tmp \
    STRIBECK_SHUTDOWN_GRACE_SECONDS=8

USER 10001:10001
WORKDIR /tmp
EXPOSE 8000

HEALTHCHECK --interval=30s --timeout=10s --start-period=20s --retries=3 \
    CMD ["python", "/opt/venv/share/stribeck/healthcheck.py"]

# Exec form: stribeck (uvicorn) is PID 1 and receives SIGTERM itself.
STOPSIGNAL SIGTERM
ENTRYPOINT ["stribeck"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8000"]
