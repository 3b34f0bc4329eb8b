// Kept apart from the protobuf-using sources: the TypeObject headers clash with protobuf's.
#include "terrain/transport/type_objects.h"

#include <mutex>

#include <terrain_idl/terrain_blocksTypeObject.h>
#include <terrain_idl/terrain_commonTypeObject.h>
#include <terrain_idl/terrain_gridTypeObject.h>
#include <terrain_idl/terrain_planTypeObject.h>
#include <terrain_idl/terrain_sensorTypeObject.h>
#include <terrain_idl/terrain_slamTypeObject.h>
#include <terrain_idl/terrain_systemTypeObject.h>

namespace terrain {
namespace transport {

void RegisterAllTypeObjects() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerterrain_commonTypes();
    registerterrain_sensorTypes();
    registerterrain_slamTypes();
    registerterrain_blocksTypes();
    registerterrain_gridTypes();
    registerterrain_planTypes();
    registerterrain_systemTypes();
  });
}

}  // namespace transport
}  // namespace terrain
