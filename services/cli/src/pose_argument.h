#pragma once
// "x,y[,yaw]" command-line poses ([m], [m], [rad]) shared by the planning subcommands.
#include <array>
#include <string>

namespace terrain {
namespace cli {

// Throws std::invalid_argument naming --option and the text when it is not x,y[,yaw].
std::array<double, 3> ParsePoseArgument(const std::string& option, const std::string& text);

}  // namespace cli
}  // namespace terrain
