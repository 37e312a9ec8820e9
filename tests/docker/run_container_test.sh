#!/usr/bin/env bash
# Runs tests/docker/container_test.mjs with a Docker engine: installs docker.io, docker-compose and
# debootstrap through scripts/setup.sh when missing, starts dockerd when none is running (and
# stops it again at the end), then runs the test.
#   LAPMESH_DOCKER_TESTS=1  the test must run: failing to get Docker is a failure
#   LAPMESH_DOCKER_TESTS=auto (scripts/test.sh's default) skip, with a message, when Docker cannot
#                           run here (no root or sudo, or dockerd does not start)
set -euo pipefail
cd "$(dirname "$0")/../.."
mode=${LAPMESH_DOCKER_TESTS:-1}
docker=${DOCKER:-docker}
[ -x /usr/bin/docker ] && docker=${DOCKER:-/usr/bin/docker}

unavailable() {
  if [ "$mode" = auto ]; then
    echo "container test: skipped: $*"
    exit 0
  fi
  echo "container test: $*" >&2
  exit 1
}

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null || unavailable "needs root or sudo (dockerd, debootstrap)"
  sudo="sudo"
fi
LAPMESH_DOCKER=1 scripts/setup.sh packages || unavailable "cannot install Docker"
[ -x /usr/bin/docker ] && docker=${DOCKER:-/usr/bin/docker}

started_dockerd=""
stop_dockerd() {
  if [ -n "$started_dockerd" ]; then
    $sudo kill "$started_dockerd" 2>/dev/null || true
    for _ in $(seq 100); do $sudo kill -0 "$started_dockerd" 2>/dev/null || break; sleep 0.2; done
  fi
}
trap stop_dockerd EXIT
if ! $sudo "$docker" info >/dev/null 2>&1; then
  echo "container test: starting dockerd (log: /tmp/lapmesh-dockerd.log)"
  $sudo dockerd >/tmp/lapmesh-dockerd.log 2>&1 &
  started_dockerd=$!
  for _ in $(seq 120); do
    $sudo "$docker" info >/dev/null 2>&1 && break
    kill -0 "$started_dockerd" 2>/dev/null || { started_dockerd=""; break; }
    sleep 0.5
  done
  $sudo "$docker" info >/dev/null 2>&1 || unavailable "dockerd does not start here (see /tmp/lapmesh-dockerd.log)"
fi

start=$(date +%s)
status=0
$sudo env DOCKER="$docker" ${LAPMESH_CA_CERTS+LAPMESH_CA_CERTS="$LAPMESH_CA_CERTS"} node tests/docker/container_test.mjs || status=$?
if [ "$status" -ne 0 ]; then
  echo "container test: failed (status $status) after $(( $(date +%s) - start )) s" >&2
  exit "$status"
fi
echo "container test: passed in $(( $(date +%s) - start )) s"
