#include "pose_argument.h"

#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace terrain {
namespace cli {

std::array<double, 3> ParsePoseArgument(const std::string& option, const std::string& text) {
  std::array<double, 3> pose{0, 0, 0};
  std::stringstream in(text);
  std::string part;
  int i = 0;
  while (std::getline(in, part, ',')) {
    char* end = nullptr;
    if (i >= 3) throw std::invalid_argument("--" + option + ": '" + text + "' is not x,y[,yaw]");
    pose[static_cast<size_t>(i)] = std::strtod(part.c_str(), &end);
    if (part.empty() || *end != '\0') throw std::invalid_argument("--" + option + ": '" + text + "' is not x,y[,yaw]");
    ++i;
  }
  if (i < 2) throw std::invalid_argument("--" + option + ": '" + text + "' is not x,y[,yaw]");
  return pose;
}

}  // namespace cli
}  // namespace terrain
