# shellcheck shell=bash
# Sourced by docker/test-deploy.sh and docker/measure-startup.sh (not run on its own).
# use_test_containers_conf DIR: write DIR/containers.conf from docker/containers.conf.in and point
# podman at it through CONTAINERS_CONF, for this shell only (the system's config is untouched).
# podman cannot raise a limit above the host's hard limit, so nofile is the host's hard limit
# (capped at 1048576, the kernel's default nr_open, when the host reports "unlimited").

use_test_containers_conf() {
    local dir="$1" nofile
    nofile="$(ulimit -Hn)"
    if [ "$nofile" = "unlimited" ]; then nofile=1048576; fi
    sed "s/@NOFILE@/$nofile/g" "$(dirname "${BASH_SOURCE[0]}")/containers.conf.in" > "$dir/containers.conf"
    export CONTAINERS_CONF="$dir/containers.conf"
}
