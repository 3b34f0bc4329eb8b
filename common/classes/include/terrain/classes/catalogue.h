#pragma once
// Terrain class catalogues. Ids are stable: they are the values in label rasters, voxels
// and messages. 255 is "unknown / unlabelled" everywhere.
//   outdoor: 0 grass, 1 bushes, 2 trees, 3 leaves, 4 wall, 5 concrete, 6 pavement, 7 asphalt
//   indoor:  0 floor, 1 grass, 2 asphalt, 3 wood, 4 sandstone
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace terrain {
namespace classes {

constexpr uint8_t kUnknown = 255;

namespace outdoor {
constexpr uint8_t kGrass = 0;
constexpr uint8_t kBushes = 1;
constexpr uint8_t kTrees = 2;
constexpr uint8_t kLeaves = 3;
constexpr uint8_t kWall = 4;
constexpr uint8_t kConcrete = 5;
constexpr uint8_t kPavement = 6;
constexpr uint8_t kAsphalt = 7;
}  // namespace outdoor

namespace indoor {
constexpr uint8_t kFloor = 0;
constexpr uint8_t kGrass = 1;
constexpr uint8_t kAsphalt = 2;
constexpr uint8_t kWood = 3;
constexpr uint8_t kSandstone = 4;
}  // namespace indoor

struct ClassInfo {
  uint8_t id;
  std::string name;
  std::array<uint8_t, 3> colour;  // RGB used in rendered class maps
};

class Catalogue {
 public:
  // "outdoor" or "indoor"; throws std::invalid_argument naming the value otherwise.
  static const Catalogue& ByName(const std::string& name);
  static const Catalogue& Outdoor();
  static const Catalogue& Indoor();

  const std::string& name() const { return name_; }
  size_t size() const { return classes_.size(); }
  const std::vector<ClassInfo>& classes() const { return classes_; }
  // Throws std::out_of_range naming the id if it is not in the catalogue.
  const ClassInfo& at(uint8_t id) const;
  bool Contains(uint8_t id) const { return id < classes_.size(); }
  // Id of a class name; throws std::invalid_argument listing the valid names.
  uint8_t IdOf(const std::string& class_name) const;
  // Names in id order (the `classes` list of grid.json).
  std::vector<std::string> Names() const;

 private:
  Catalogue(std::string name, std::vector<ClassInfo> classes);
  std::string name_;
  std::vector<ClassInfo> classes_;
};

}  // namespace classes
}  // namespace terrain
