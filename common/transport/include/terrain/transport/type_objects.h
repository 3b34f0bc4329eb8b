#pragma once

namespace terrain {
namespace transport {

// Registers the TypeObjects of every wire type once per process (thread-safe). Content
// filters need them, and so does discovery: Fast DDS 2.9 builds a dynamic type for every
// remote writer's type and crashes on a sequence whose element type is unknown locally
// (eProsima/Fast-DDS#2184), so every type must be known before a participant matches anyone.
void RegisterAllTypeObjects();

}  // namespace transport
}  // namespace terrain
