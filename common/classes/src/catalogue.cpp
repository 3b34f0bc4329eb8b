#include "terrain/classes/catalogue.h"

#include <stdexcept>

namespace terrain {
namespace classes {

Catalogue::Catalogue(std::string name, std::vector<ClassInfo> classes)
    : name_(std::move(name)), classes_(std::move(classes)) {}

const Catalogue& Catalogue::Outdoor() {
  static const Catalogue kOutdoor("outdoor", {
                                                 {0, "grass", {76, 175, 80}},
                                                 {1, "bushes", {27, 94, 32}},
                                                 {2, "trees", {121, 85, 72}},
                                                 {3, "leaves", {255, 152, 0}},
                                                 {4, "wall", {183, 28, 28}},
                                                 {5, "concrete", {158, 158, 158}},
                                                 {6, "pavement", {255, 235, 59}},
                                                 {7, "asphalt", {55, 71, 79}},
                                             });
  return kOutdoor;
}

const Catalogue& Catalogue::Indoor() {
  static const Catalogue kIndoor("indoor", {
                                               {0, "floor", {189, 189, 189}},
                                               {1, "grass", {76, 175, 80}},
                                               {2, "asphalt", {55, 71, 79}},
                                               {3, "wood", {141, 110, 99}},
                                               {4, "sandstone", {255, 204, 128}},
                                           });
  return kIndoor;
}

const Catalogue& Catalogue::ByName(const std::string& name) {
  if (name == "outdoor") return Outdoor();
  if (name == "indoor") return Indoor();
  throw std::invalid_argument("unknown class catalogue '" + name + "' (expected outdoor or indoor)");
}

const ClassInfo& Catalogue::at(uint8_t id) const {
  if (!Contains(id)) {
    throw std::out_of_range("class id " + std::to_string(id) + " is not in the " + name_ +
                            " catalogue (0.." + std::to_string(classes_.size() - 1) + ")");
  }
  return classes_[id];
}

uint8_t Catalogue::IdOf(const std::string& class_name) const {
  std::string valid;
  for (const auto& c : classes_) {
    if (c.name == class_name) return c.id;
    valid += (valid.empty() ? "" : ", ") + c.name;
  }
  throw std::invalid_argument("unknown " + name_ + " class '" + class_name + "' (valid: " + valid + ")");
}

std::vector<std::string> Catalogue::Names() const {
  std::vector<std::string> names;
  for (const auto& c : classes_) names.push_back(c.name);
  return names;
}

}  // namespace classes
}  // namespace terrain
