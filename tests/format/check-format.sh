#!/usr/bin/env bash
# Format check: the C and C++ files of the folders below must be exactly as clang-format
# (.clang-format at the repository root) writes them. The list grows as the tree is brought to the house
# style; a folder in it stays formatted. Exit 0 when every file conforms, 1 with the
# differences otherwise, 2 when clang-format is missing.
#   tests/format/check-format.sh            check
#   tests/format/check-format.sh --fix      rewrite the files in place
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
FORMATTED=(
  common/map_types
  common/msg_conversions
  common/transport/include/terrain/transport/bus.h
  common/transport/include/terrain/transport/in_process_bus.h
  common/transport/src/in_process_bus.cpp
  common/core/include/terrain/core/subcommands.h
  common/core/src/subcommands.cpp
  services/grid_server/lib/include/terrain/grid_server/grid_query.h
  services/grid_server/lib/src/grid_query.cpp
  services/foxglove_bridge
  services/recorder/foxglove
  services/recorder/lib/include/terrain/recorder/convert.h
  services/recorder/lib/src/convert.cpp
  tests/integration/foxglove_bridge_node_test.cpp
  tests/integration/mcap_node_dir.h
  tests/integration/recorder_demo.h
  tests/integration/recorder_foxglove_test.cpp
  tests/interop
  tests/node
  tests/octomap_files
  tests/support/include/terrain/testing/classifier_samples.h
  tests/support/include/terrain/testing/foxglove_client.h
  tests/support/include/terrain/testing/grid_samples.h
  tests/support/include/terrain/testing/octree_messages.h
  tests/support/include/terrain/testing/planner_samples.h
  tests/support/src/classifier_samples.cpp
  tests/support/src/foxglove_client.cpp
  tests/support/src/grid_samples.cpp
  tests/support/src/octree_messages.cpp
  tests/support/src/planner_samples.cpp
  tests/unit/foxglove_bridge_test.cpp
  tests/unit/in_process_bus_test.cpp
  tests/unit/map_types_test.cpp
)
CLANG_FORMAT=${CLANG_FORMAT:-clang-format}
if ! command -v "$CLANG_FORMAT" > /dev/null; then
  echo "check-format: $CLANG_FORMAT not found (Debian package clang-format)" >&2
  exit 2
fi
mapfile -t files < <(find "${FORMATTED[@]}" -type f \( -name '*.h' -o -name '*.cpp' -o -name '*.c' \) | sort)
if [[ "${1:-}" == "--fix" ]]; then
  "$CLANG_FORMAT" -i "${files[@]}"
  echo "check-format: formatted ${#files[@]} files"
  exit 0
fi
bad=0
for f in "${files[@]}"; do
  if ! diff -u "$f" <("$CLANG_FORMAT" "$f") > /dev/null; then
    echo "check-format: $f is not formatted (tests/format/check-format.sh --fix):"
    diff -u "$f" <("$CLANG_FORMAT" "$f") | head -20 || true
    bad=1
  fi
done
[[ $bad == 0 ]] && echo "check-format: ${#files[@]} files conform"
exit $bad
