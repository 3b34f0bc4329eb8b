#!/usr/bin/env bash
# cmake --install into a fresh prefix, then the installed tree on its own: every executable and
# resource is there; with the source tree hidden (a tmpfs mounted over it in a private mount
# namespace: as if it were moved away) and nothing of it in the environment, the services find
# their options, robot description and DDS profiles under PREFIX/share/terrain (the grid service
# runs under the installed launcher); without PREFIX/share/terrain they refuse to start with a
# message naming it (no fallback to the source tree). Needs root (unshare, mount), like the
# system test.
#   install_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD=$1
SOURCE=$2
PREFIX=$(mktemp -d /tmp/terrain-install-test.XXXXXX)  # outside the source tree, which is hidden below
trap 'rm -rf "$PREFIX"' EXIT
fail() { echo "install_test: FAIL: $*" >&2; exit 1; }

cmake --install "$BUILD" --prefix "$PREFIX" > "$PREFIX.log" 2>&1 || { cat "$PREFIX.log"; fail "cmake --install"; }
rm -f "$PREFIX.log"
for exe in terrain terrain-ingest terrain-pose-bridge terrain-octree terrain-classifier terrain-grid \
           terrain-planner terrain-recorder terrain-discovery-server terrain-foxglove-bridge terrain-launch; do
  [ -x "$PREFIX/bin/$exe" ] || fail "$PREFIX/bin/$exe missing"
done
for f in config/octree.pbtxt config/grid.pbtxt config/planner.pbtxt config/foxglove_bridge.pbtxt robots/messor2.pbtxt \
         dds/profiles.xml dds/clean-stale-shm.py launch/single_host.json launch/robot.json \
         security/make-security.sh systemd/install.sh systemd/terrain@.service; do
  [ -f "$PREFIX/share/terrain/$f" ] || fail "$PREFIX/share/terrain/$f missing"
done
[ -L "$PREFIX/share/terrain/config" ] && fail "share/terrain/config is a link into the source tree"

# Everything below runs with the source tree hidden, from the prefix, in a clean environment.
domain=${TERRAIN_DDS_DOMAIN:-185}
cat > "$PREFIX/run-installed.sh" <<RUN
#!/usr/bin/env bash
set -euo pipefail
mount -t tmpfs tmpfs "$SOURCE"
[ -z "\$(ls -A "$SOURCE")" ] || { echo "source tree still visible"; exit 1; }
cd "$PREFIX"
fail() { echo "install_test: FAIL: \$*" >&2; exit 1; }
"$PREFIX/bin/terrain-grid" --print-config > grid.txt || fail "terrain-grid --print-config"
grep -q "resolution" grid.txt || fail "terrain-grid printed no grid options"
"$PREFIX/bin/terrain" config --message terrain.planner.PlannerServiceOptions \
  "$PREFIX/share/terrain/config/planner.pbtxt" > /dev/null || fail "terrain config planner.pbtxt"
"$PREFIX/bin/terrain-launch" --help | grep -q "PREFIX/bin" || fail "terrain-launch --help"
cat > one.json <<JSON
{"description": "the grid service alone", "services": [
  {"name": "grid", "command": ["terrain-grid", "--config", "\\\${TERRAIN_CONFIG_DIR}/grid.pbtxt",
   "--domain", "$domain"], "restart": "never"}]}
JSON
"$PREFIX/bin/terrain-launch" --launch one.json --state-dir state > launch.log 2>&1 &
launcher=\$!
for _ in \$(seq 1 150); do
  grep -q "terrain-grid ready" state/logs/grid.log 2>/dev/null && break
  sleep 0.2
done
if ! grep -q "terrain-grid ready" state/logs/grid.log 2>/dev/null; then
  cat launch.log state/logs/grid.log 2>/dev/null || true
  kill "\$launcher" || true
  fail "terrain-grid did not start from the prefix"
fi
kill -TERM "\$launcher"
wait "\$launcher" || { cat launch.log; fail "terrain-launch did not stop cleanly"; }
# Without the installed resources: refused (exit 1, not a crash), naming the missing file.
mv share/terrain share/terrain.away
status=0
"$PREFIX/bin/terrain-grid" --print-config > refused.txt 2>&1 || status=\$?
[ "\$status" = 1 ] || { cat refused.txt; fail "terrain-grid without PREFIX/share/terrain: exit \$status, expected 1"; }
grep -q "$PREFIX/share/terrain/config/grid.pbtxt" refused.txt || { cat refused.txt; fail "no message naming the missing options file"; }
mv share/terrain.away share/terrain
echo "installed tree ok with the source tree hidden"
RUN
chmod +x "$PREFIX/run-installed.sh"
env -i PATH=/usr/bin:/bin HOME="$PREFIX" unshare --mount --propagation private "$PREFIX/run-installed.sh" \
  || fail "the installed tree does not run on its own"
echo "install_test: ok ($PREFIX)"
