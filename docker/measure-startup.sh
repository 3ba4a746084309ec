#!/usr/bin/env bash
# Cold-start-to-healthy time of the built image: `podman run` until the first 200 from /healthz,
# repeated N times (default 7); prints each run, then min / median / max, the median CPU time the
# service used to get healthy (independent of other load), and the load average.
# Each container is removed right after its measurement (and by a trap on exit).
#
# Usage (as root, after docker/test-deploy.sh built the image):  docker/measure-startup.sh [N]
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
image="${STRIBECK_IMAGE:-localhost/stribeck:test}"
runs="${1:-7}"

work="$(mktemp -d /tmp/stribeck-startup.XXXXXX)"
container=""
cleanup() {
    if [ -n "$container" ]; then podman rm --force --time 0 "$container" >/dev/null 2>&1 || true; fi
    rm -rf "$work"
}
trap cleanup EXIT
# shellcheck source=docker/podman-conf.sh
. "$repo/docker/podman-conf.sh"
use_test_containers_conf "$work"

times=()
cpus=()
for run in $(seq "$runs"); do
    started="$(date +%s%N)"
    container="$(podman run --detach --read-only --publish 127.0.0.1::8000 "$image" 2>/dev/null)"
    url="http://$(podman port "$container" 8000/tcp)/healthz"
    for _ in $(seq 600); do   # 30 s at most
        curl --silent --fail --output /dev/null --max-time 1 "$url" && break
        sleep 0.05
    done
    curl --silent --fail --output /dev/null --max-time 1 "$url" || { echo "run $run: no /healthz within 30 s" >&2; exit 1; }
    elapsed="$(awk -v a="$started" -v b="$(date +%s%N)" 'BEGIN { printf "%.2f", (b - a) / 1e9 }')"
    # CPU the service itself used to get there (user + system, all threads; clock ticks of 1/100 s):
    # unlike the wall time, this does not grow when other work shares the cores.
    cpu="$(podman exec "$container" awk '{ printf "%.2f", ($14 + $15) / 100 }' /proc/1/stat)"
    podman rm --force --time 0 "$container" >/dev/null 2>&1; container=""
    times+=("$elapsed"); cpus+=("$cpu")
    echo "run $run: healthy after $elapsed s (service CPU $cpu s)"
done
printf '%s\n' "${times[@]}" | sort -n | awk '{ t[NR] = $1 } END {
    printf "cold start to healthy over %d runs: min %.2f s, median %.2f s, max %.2f s\n",
           NR, t[1], (NR % 2 ? t[(NR + 1) / 2] : (t[NR / 2] + t[NR / 2 + 1]) / 2), t[NR] }'
printf '%s\n' "${cpus[@]}" | sort -n | awk '{ c[NR] = $1 } END {
    printf "service CPU to healthy: median %.2f s\n", (NR % 2 ? c[(NR + 1) / 2] : (c[NR / 2] + c[NR / 2 + 1]) / 2) }'
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"
