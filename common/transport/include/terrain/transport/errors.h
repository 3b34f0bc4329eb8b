#pragma once
#include <stdexcept>

namespace terrain {
namespace transport {

// Thrown when DDS entities cannot be created (bad profile name, bad XML, bad domain) or a
// sample cannot be written. The message names the topic, the profile and the file.
class TransportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace transport
}  // namespace terrain
