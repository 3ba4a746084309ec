#!/usr/bin/env bash
# Ensure a local Debian base image exists for `podman build --build-arg BASE_IMAGE=...`.
#
# Why: these machines reach no container registry, so `python:3.11-slim` cannot be pulled.
# A `debootstrap --variant=minbase` root filesystem imported with `podman import` gives an
# equivalent bookworm base (Python 3.11 from Debian, installed by the Dockerfile).
# The Debian mirror is the one the host's apt already uses, read at run time, so no mirror
# host name is ever written into the repository; STRIBECK_DEBIAN_MIRROR overrides it.
#
# Usage: docker/base-image.sh [IMAGE]   (default localhost/debian-base:bookworm)
# Prints nothing on success except progress on stderr; idempotent: an existing image is reused.
set -euo pipefail

image="${1:-localhost/debian-base:bookworm}"
suite="bookworm"   # Python 3.11, matching the wheels pinned in docker/constraints.txt

if podman image exists "$image"; then
    echo "base image $image: cached" >&2
    exit 0
fi

host_debian_mirror() {
    # The archive (not -security/-updates) that serves "$suite" to the host's apt.
    # shellcheck disable=SC2016  # $(SITE) is apt's format field, not a shell expansion
    apt-get indextargets --format '$(SITE) $(CODENAME)' 'Identifier: Packages' 2>/dev/null \
        | awk -v s="$suite" '$2 == s { print $1; exit }'
}

mirror="${STRIBECK_DEBIAN_MIRROR:-$(host_debian_mirror)}"
if [ -z "$mirror" ]; then
    echo "base-image: cannot find a Debian $suite mirror in the host's apt sources;" \
         "set STRIBECK_DEBIAN_MIRROR" >&2
    exit 1
fi

rootfs="$(mktemp -d /tmp/stribeck-rootfs.XXXXXX)"
trap 'rm -rf "$rootfs"' EXIT

echo "base image $image: debootstrap $suite (minbase) from the host's mirror" >&2
# Bounded: it takes ~30 s here; a stalled mirror must not hang CI.
timeout 900 debootstrap --variant=minbase "$suite" "$rootfs" "$mirror" >/dev/null
# Keep the image small: apt lists and caches are refetched by the Dockerfile's apt-get update.
rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
tar -C "$rootfs" -c . | podman import --quiet - "$image" >/dev/null
echo "base image $image: imported" >&2
