#!/usr/bin/env bash
# Makes sure the Docker base image (default debian:bookworm) exists. When it is missing and cannot
# be pulled (no Docker Hub on this network), builds it locally from the Debian mirror with
# debootstrap, as close to the official image as a minbase install gets: apt sources for the
# release, its updates and security, and no package lists or .deb files left behind.
#   docker/make-base-image.sh [IMAGE]        IMAGE is debian:<suite> (default debian:bookworm)
# Environment: DOCKER (the client, default docker), LAPMESH_DEBIAN_MIRROR (http://deb.debian.org/debian).
# Needs root for debootstrap (scripts/setup.sh installs it with LAPMESH_DOCKER=1).
set -euo pipefail

image=${1:-debian:bookworm}
docker=${DOCKER:-docker}
mirror=${LAPMESH_DEBIAN_MIRROR:-http://deb.debian.org/debian}

if "$docker" image inspect "$image" >/dev/null 2>&1; then
  exit 0
fi
echo "make-base-image: $image is missing; trying docker pull"
if timeout 120 "$docker" pull "$image"; then
  exit 0
fi

case "$image" in
  debian:*) suite=${image#debian:} ;;
  *) echo "make-base-image: can only build debian:<suite> images, not $image" >&2; exit 2 ;;
esac
command -v debootstrap >/dev/null 2>&1 || {
  echo "make-base-image: debootstrap is not installed (LAPMESH_DOCKER=1 scripts/setup.sh installs it)" >&2
  exit 2
}
[ "$(id -u)" -eq 0 ] || { echo "make-base-image: debootstrap needs root" >&2; exit 2; }

root=$(mktemp -d /tmp/lapmesh-base.XXXXXX)
trap 'rm -rf "$root"' EXIT
echo "make-base-image: pull failed; debootstrap --variant=minbase $suite from $mirror"
debootstrap --variant=minbase "$suite" "$root" "$mirror" >"$root.log" 2>&1 || {
  tail -20 "$root.log" >&2
  exit 1
}
rm -f "$root.log"

security=${mirror%/debian}/debian-security
rm -f "$root/etc/apt/sources.list"
cat >"$root/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $mirror
Suites: $suite $suite-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: $security
Suites: $suite-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
# As in the official image: apt removes downloaded .debs after installing them.
cat >"$root/etc/apt/apt.conf.d/docker-clean" <<'EOF'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
EOF
rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/*.bin "$root"/var/cache/apt/archives/*.deb \
  "$root"/var/log/* "$root"/tmp/*

tar --numeric-owner -C "$root" -c . | "$docker" import --change 'CMD ["bash"]' - "$image" >/dev/null
echo "make-base-image: imported $image ($("$docker" image inspect -f '{{.Size}}' "$image") bytes)"
