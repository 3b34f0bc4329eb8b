#!/usr/bin/env bash
# Installs the systemd unit of the terrain services for this host and enables it.
#   deploy/systemd/install.sh robot|workstation|single_host [--prefix P] [--no-start]
# The unit runs the installed tree of prefix P (default /usr/local): install it first with
#   cmake --install build --prefix P
# (P/bin/terrain-launch and the services, P/share/terrain/launch/<role>.json). Host settings:
# /etc/terrain/<role>.env (created with the defaults if missing).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
role=${1:-}
case "$role" in
  robot|workstation|single_host) ;;
  *) echo "usage: $0 robot|workstation|single_host [--prefix P] [--no-start]" >&2; exit 2 ;;
esac
shift
PREFIX=/usr/local
START=1
while [ $# -gt 0 ]; do
  case "$1" in
    --prefix) PREFIX=${2:?--prefix needs a directory}; shift 2 ;;
    --no-start) START=0; shift ;;
    *) echo "$0: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
PREFIX="$(cd "$PREFIX" 2>/dev/null && pwd)" || { echo "prefix $PREFIX does not exist" >&2; exit 1; }
[ -f "$PREFIX/share/terrain/launch/$role.json" ] || { echo "$PREFIX/share/terrain/launch/$role.json missing (cmake --install build --prefix $PREFIX)" >&2; exit 1; }
[ -x "$PREFIX/bin/terrain-octree" ] || { echo "$PREFIX/bin has no terrain-octree (cmake --install build --prefix $PREFIX)" >&2; exit 1; }
sed "s|@TERRAIN_PREFIX@|$PREFIX|g" "$HERE/terrain@.service" > /etc/systemd/system/terrain@.service
mkdir -p /etc/terrain
if [ ! -f "/etc/terrain/$role.env" ]; then
  cat > "/etc/terrain/$role.env" <<ENV
# Settings of terrain@$role (variables of $PREFIX/share/terrain/launch/$role.json; see its "defaults").
# WORKSTATION_IP=192.168.1.20
# DATASET=/data/run1
# MODEL=/var/lib/terrain/models/outdoor
# CLASSIFIER_REPLICAS=1
# TERRAIN_DDS_SECURITY=/etc/terrain/security/$role
ENV
fi
systemd-analyze verify /etc/systemd/system/terrain@.service 2>/dev/null || true
systemctl daemon-reload
systemctl enable "terrain@$role.service"
[ "$START" = 0 ] || systemctl restart "terrain@$role.service"
echo "terrain@$role installed ($PREFIX); logs: journalctl -u terrain@$role, /var/lib/terrain/$role/logs"
