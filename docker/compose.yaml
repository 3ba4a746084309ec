# The stribeck service with Docker Compose (for machines with a Docker engine and registry access):
#   STRIBECK_API_KEY=change-me docker compose -f docker/compose.yaml up --build -d
#   curl http://127.0.0.1:8000/healthz
# Without a registry, build on a local base first (see docs/container.md) and set BASE_IMAGE.
# The run options mirror what docker/test-deploy.sh verifies with podman.
services:
  stribeck:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim-bookworm}
    image: stribeck:latest
    ports:
      - "127.0.0.1:8000:8000"        # loopback only; put a TLS proxy in front to expose it
    environment:
      # Empty: no key (every /v1 route open). Set it for anything but a local trial.
      STRIBECK_API_KEY: ${STRIBECK_API_KEY:-}
      STRIBECK_LOG_LEVEL: ${STRIBECK_LOG_LEVEL:-warning}
    read_only: true
    tmpfs:
      - /tmp                         # HOME and MPLCONFIGDIR of the image point here
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true
    stop_signal: SIGTERM
    stop_grace_period: 10s
    restart: unless-stopped
