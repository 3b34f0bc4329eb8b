#pragma once
// Where the executables find their installed resources: options files (config/), robot
// descriptions (robots/), DDS profiles (dds/) and launch files (launch/).
//
// The share directory is, in this order:
//   1. $TERRAIN_SHARE_DIR, when set;
//   2. <directory of the running executable>/../share/terrain: an installed
//      tree (`cmake --install build --prefix P` puts binaries in P/bin and the resources in
//      P/share/terrain), and the build tree (CMake links build/share/terrain/* to deploy/*, so
//      build/bin and build/tests see the same layout).
// Nothing is found through the path of the source tree at build time. A missing resource is
// reported by whoever opens it (with this path in the message), as any missing file.
#include <string>

namespace terrain {

// The share directory (see above).
std::string ShareDirectory();

// ShareDirectory() + "/" + relative, e.g. ResourcePath("config/grid.pbtxt").
std::string ResourcePath(const std::string& relative);

}  // namespace terrain
