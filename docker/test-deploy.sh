#!/usr/bin/env bash
# Containerized deployment test of the stribeck service, with rootful podman.
#
# On a fresh Debian machine this installs podman/runc/debootstrap/curl, makes a local bookworm
# base image (no registry is reachable here; docker/base-image.sh), builds docker/Dockerfile,
# runs the image with its port on 127.0.0.1 only, a read-only root filesystem, no capabilities
# and an API key from the environment, then checks for real:
#   /healthz within the start-up limit, /readyz, /v1/resolve for pinv/gpm/qp against maths
#   computed on the host (docker/check_deployment.py), a short /v1/simulate, 401 without the key
#   and 200 with it, a PNG answered 501 (the image has no extras), the image is at most 600 MB,
#   PID 1 runs as a non-root uid, writes outside /tmp fail, the image's HEALTHCHECK passes (and
#   fails without libgomp1), and `podman stop` during a long simulation ends the service with
#   exit code 0 within 10 s.
# Everything it starts is removed on exit (trap); on any failure it prints the container's logs
# and exits non-zero. Images are kept on purpose: the cached base and build layers make a rerun
# take seconds.
#
# Usage (as root):  docker/test-deploy.sh
# Environment:      STRIBECK_IMAGE (default localhost/stribeck:test),
#                   STRIBECK_BASE_IMAGE (default localhost/debian-base:bookworm),
#                   STRIBECK_PYTHON (host Python with numpy + the project; default .venv/bin/python),
#                   PIP_INDEX_URL / PIP_EXTRA_INDEX_URL / PIP_TRUSTED_HOST / PIP_FIND_LINKS and
#                   http(s)_proxy / no_proxy are passed to the build when set.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
image="${STRIBECK_IMAGE:-localhost/stribeck:test}"
base_image="${STRIBECK_BASE_IMAGE:-localhost/debian-base:bookworm}"
python="${STRIBECK_PYTHON:-$repo/.venv/bin/python}"
build_limit_s=1800     # a cold build takes 1.5-5 min here; anything near this is a hang
healthy_limit_s=30     # give up waiting for /healthz after this (the target is <= 2 s)
checks_limit_s=300     # the HTTP checks take a few seconds
stop_limit_s=10        # `podman stop` must end the service within this, with exit code 0
size_limit_mb=600      # the image ships the runtime only (no extras, no pip): docs/container.md

log() { printf '[test-deploy] %s\n' "$*" >&2; }
fail() { log "FAIL: $*"; exit 1; }
now_ns() { date +%s%N; }
seconds_since() { awk -v a="$1" -v b="$(now_ns)" 'BEGIN { printf "%.2f", (b - a) / 1e9 }'; }

[ "$(id -u)" -eq 0 ] || fail "run as root: the recipe that works here is rootful podman"

# ------------------------------------------------------------------ clean-up on every exit
work="$(mktemp -d /tmp/stribeck-deploy.XXXXXX)"
container=""
cleanup() {
    local rc=$?
    trap - EXIT
    if [ -n "${in_flight:-}" ]; then kill "$in_flight" 2>/dev/null || true; fi
    if [ -n "$container" ]; then
        if [ "$rc" -ne 0 ]; then
            log "container logs ($container):"
            podman logs "$container" >&2 2>&1 || true
        fi
        podman rm --force --time 0 "$container" >/dev/null 2>&1 || true
    fi
    if [ -n "${probe:-}" ]; then podman rm --force --time 0 "$probe" >/dev/null 2>&1 || true; fi
    rm -rf "$work"
    if [ "$rc" -eq 0 ]; then log "PASSED"; else log "FAILED (exit $rc)"; fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# ------------------------------------------------------------------ tools (idempotent)
missing=()
for tool in podman runc debootstrap curl; do
    command -v "$tool" >/dev/null || missing+=("$tool")
done
if [ "${#missing[@]}" -gt 0 ]; then
    log "installing ${missing[*]} with apt-get"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq podman runc debootstrap curl >/dev/null
fi

# podman settings for this run only (runc, cgroupfs, host-bounded ulimits); see the template.
# shellcheck source=docker/podman-conf.sh
. "$repo/docker/podman-conf.sh"
use_test_containers_conf "$work"

if [ ! -x "$python" ]; then
    log "no host Python at $python: creating the project venv (make venv)"
    make -C "$repo" venv >/dev/null
fi

# ------------------------------------------------------------------ build
started="$(now_ns)"
"$repo/docker/base-image.sh" "$base_image"

build_args=(--build-arg "BASE_IMAGE=$base_image")
for var in PIP_INDEX_URL PIP_EXTRA_INDEX_URL PIP_TRUSTED_HOST \
           http_proxy https_proxy no_proxy HTTP_PROXY HTTPS_PROXY NO_PROXY; do
    if [ -n "${!var:-}" ]; then build_args+=(--build-arg "$var=${!var}"); fi
done
# PIP_FIND_LINKS: URLs pass through; a host directory is mounted read-only at the same path
# when it holds files; anything else (e.g. an empty /opt/wheels) only exists on the host: dropped.
find_links=()
for link in ${PIP_FIND_LINKS:-}; do
    case "$link" in
        *://*) find_links+=("$link") ;;
        *) if [ -d "$link" ] && [ -n "$(ls -A "$link")" ]; then
               find_links+=("$link"); build_args+=(--volume "$link:$link:ro")
           else
               log "PIP_FIND_LINKS entry $link does not exist in the build (empty or missing): not passed"
           fi ;;
    esac
done
if [ "${#find_links[@]}" -gt 0 ]; then build_args+=(--build-arg "PIP_FIND_LINKS=${find_links[*]}"); fi
# The host's CA bundle as a build secret: pip inside the build trusts what the host trusts,
# and the bundle is never stored in a layer.
ca_bundle="${PIP_CERT:-/etc/ssl/certs/ca-certificates.crt}"
if [ -f "$ca_bundle" ]; then build_args+=(--secret "id=hostca,src=$ca_bundle"); fi

log "building $image"
# --pull=never: the base is local, no registry is asked; --force-rm: a failed build leaves no
# intermediate containers behind.
if ! timeout "$build_limit_s" podman build --format docker --network host --pull=never --force-rm \
        "${build_args[@]}" --tag "$image" --file "$repo/docker/Dockerfile" "$repo" > "$work/build.log" 2>&1; then
    tail -n 60 "$work/build.log" >&2
    fail "podman build failed or took over $build_limit_s s (last 60 lines above)"
fi
build_s="$(seconds_since "$started")"
image_bytes="$(podman image inspect --format '{{.Size}}' "$image")"
log "built in ${build_s} s (base image included); image size $((image_bytes / 1000000)) MB"
# What the venv holds, per distribution (docs/container.md keeps the table of a measured build).
podman run --rm -i --network none --read-only --entrypoint python "$image" - \
    < "$repo/docker/image_sizes.py" > "$work/sizes.md" 2>"$work/sizes.err" \
    || { cat "$work/sizes.err" >&2; fail "docker/image_sizes.py failed in the image"; }
log "largest distributions in /opt/venv (MB): $(awk -F'|' 'NR > 2 && NR <= 10 { gsub(/ /, "", $2); gsub(/ /, "", $3); printf "%s %s, ", $2, $3 }' "$work/sizes.md")..."

# ------------------------------------------------------------------ run
api_key="$(head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n')"
started="$(now_ns)"
# The key travels in the environment (`--env NAME` copies it from ours), never on a command line.
export STRIBECK_API_KEY="$api_key"
container="$(podman run --detach --read-only --cap-drop ALL --security-opt no-new-privileges \
    --publish 127.0.0.1::8000 --env STRIBECK_API_KEY "$image" 2>"$work/run.err")" \
    || { cat "$work/run.err" >&2; fail "podman run failed"; }
published="$(podman port "$container" 8000/tcp)"
case "$published" in
    127.0.0.1:*) port="${published#127.0.0.1:}" ;;
    *) fail "port 8000 published on '$published', expected 127.0.0.1 only" ;;
esac
base_url="http://127.0.0.1:$port"

until curl --silent --fail --output /dev/null --max-time 1 "$base_url/healthz"; do
    [ "$(podman inspect --format '{{.State.Running}}' "$container")" = "true" ] \
        || fail "container exited before /healthz answered"
    awk -v s="$(seconds_since "$started")" -v l="$healthy_limit_s" 'BEGIN { exit !(s > l) }' \
        && fail "/healthz did not answer within $healthy_limit_s s"
    sleep 0.05
done
healthy_s="$(seconds_since "$started")"
log "cold start to healthy: ${healthy_s} s (podman run -> first 200 from /healthz)"

# ------------------------------------------------------------------ checks from outside
failures=0
check() {  # check NAME COMMAND...: runs COMMAND, counts a failure instead of exiting
    local name="$1"; shift
    if "$@"; then log "  PASS  $name"; else log "  FAIL  $name"; failures=$((failures + 1)); fi
}

log "HTTP checks against $base_url"
if ! (cd "$repo" && timeout "$checks_limit_s" "$python" docker/check_deployment.py "$base_url") >&2; then
    log "  FAIL  HTTP checks (docker/check_deployment.py, lines above)"
    failures=$((failures + 1))
fi

log "container checks"
check "image size $((image_bytes / 1000000)) MB <= $size_limit_mb MB" test "$image_bytes" -le "$((size_limit_mb * 1000000))"
pid1_uids="$(podman exec "$container" awk '/^Uid:/ { print $2, $3, $4, $5 }' /proc/1/status)"
check "PID 1 runs as non-root (real/effective/saved/fs uid: $pid1_uids)" \
    awk -v u="$pid1_uids" 'BEGIN { n = split(u, a, " "); for (i = 1; i <= n; i++) if (a[i] == 0) exit 1; exit n != 4 }'
pid1_cmd="$(podman exec "$container" sh -c "tr '\\0' ' ' < /proc/1/cmdline")"
check "PID 1 is the service (${pid1_cmd% })" grep -q 'stribeck serve' <<<"$pid1_cmd"
check "root filesystem is mounted read-only" \
    test "$(podman inspect --format '{{.HostConfig.ReadonlyRootfs}}' "$container")" = "true"
check "writing into the image fails (read-only root)" \
    bash -c "! podman exec '$container' sh -c 'echo x > /opt/venv/probe' 2>/dev/null"
check "writing into /tmp works (tmpfs)" podman exec "$container" sh -c 'echo x > /tmp/probe'
check "the image's HEALTHCHECK passes (imports compiled modules, GET /healthz)" \
    podman healthcheck run "$container"
# ... and fails without libgomp1 (masked by an empty file in a second, short-lived container),
# for the reason it names: the library, not the missing server.
probe="stribeck-deploy-probe-$$"
libgomp_masked="$(podman run --rm --name "$probe" --no-healthcheck --read-only --network none \
    --volume "/dev/null:/usr/lib/$(uname -m)-linux-gnu/libgomp.so.1:ro" \
    --entrypoint python "$image" /opt/venv/share/stribeck/healthcheck.py 2>&1)" && masked_rc=0 || masked_rc=$?
masked_fails=false
if [ "$masked_rc" = 1 ] && grep -q libgomp <<<"$libgomp_masked"; then masked_fails=true; fi
check "the HEALTHCHECK fails when libgomp1 is missing (rc $masked_rc: ${libgomp_masked//$'\n'/ })" \
    "$masked_fails"

# ------------------------------------------------------------------ graceful stop
# Stopped while a long simulation is running (200 000 steps, over a minute of work), so the
# SIGTERM path that matters is exercised: the job is cancelled and answered, uvicorn drains and
# exits 0 well before podman's SIGKILL deadline.
long_simulation='{"resolver": "qp", "duration": 2000.0, "control_period": 0.01}'
curl --silent --output /dev/null --write-out '%{http_code}' --max-time 60 \
    -H "Authorization: Bearer $api_key" -H 'Content-Type: application/json' \
    --data "$long_simulation" "$base_url/v1/simulate" > "$work/in-flight.code" 2>/dev/null &
in_flight=$!
sleep 1
started="$(now_ns)"
# (podman 4.3 without systemd logs an error about healthcheck timers here: kept in stop.err.)
podman stop --time "$stop_limit_s" "$container" >/dev/null 2>"$work/stop.err" \
    || { cat "$work/stop.err" >&2; fail "podman stop failed"; }
stop_s="$(seconds_since "$started")"
wait "$in_flight" || true
in_flight_code="$(cat "$work/in-flight.code")"
exit_code="$(podman inspect --format '{{.State.ExitCode}}' "$container")"
check "podman stop: exit code 0 (got $exit_code)" test "$exit_code" = "0"
check "podman stop: stopped in ${stop_s} s < ${stop_limit_s} s, with a simulation running" \
    awk -v s="$stop_s" -v l="$stop_limit_s" 'BEGIN { exit !(s < l) }'
check "podman stop: the running simulation was answered 503 (got ${in_flight_code:-none})" \
    test "$in_flight_code" = "503"

log "summary: build ${build_s} s, image $((image_bytes / 1000000)) MB, healthy after ${healthy_s} s, stop ${stop_s} s"
[ "$failures" -eq 0 ] || fail "$failures check group(s) failed"
