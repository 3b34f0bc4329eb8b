#!/usr/bin/env bash
# Installs the systemd unit of the terrain services for this host and enables it.
#   deploy/systemd/install.sh robot|workstation|single_host [--no-start]
# The unit runs the binaries of this source tree's build/ (build first: deploy/run-tests.sh or
# cmake). Host settings: /etc/terrain/<role>.env (created with the defaults if missing).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
role=${1:-}
case "$role" in
  robot|workstation|single_host) ;;
  *) echo "usage: $0 robot|workstation|single_host [--no-start]" >&2; exit 2 ;;
esac
[ -f "$ROOT/deploy/launch/$role.json" ] || { echo "$ROOT/deploy/launch/$role.json missing" >&2; exit 1; }
[ -x "$ROOT/build/bin/terrain-octree" ] || { echo "build first: $ROOT/build/bin has no terrain-octree" >&2; exit 1; }
sed "s|@TERRAIN_ROOT@|$ROOT|g" "$ROOT/deploy/systemd/terrain@.service" > /etc/systemd/system/terrain@.service
mkdir -p /etc/terrain
if [ ! -f "/etc/terrain/$role.env" ]; then
  cat > "/etc/terrain/$role.env" <<ENV
# Settings of terrain@$role (variables of deploy/launch/$role.json; see its "defaults").
# WORKSTATION_IP=192.168.1.20
# DATASET=/data/run1
# MODEL=$ROOT/build/models/outdoor
# CLASSIFIER_REPLICAS=1
# TERRAIN_DDS_SECURITY=/etc/terrain/security/$role
ENV
fi
systemd-analyze verify /etc/systemd/system/terrain@.service 2>/dev/null || true
systemctl daemon-reload
systemctl enable "terrain@$role.service"
[ "${2:-}" = "--no-start" ] || systemctl restart "terrain@$role.service"
echo "terrain@$role installed; logs: journalctl -u terrain@$role, /var/lib/terrain/$role/logs"
