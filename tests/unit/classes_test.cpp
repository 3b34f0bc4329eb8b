#include <gtest/gtest.h>

#include "terrain/classes/catalogue.h"

namespace terrain {
namespace {

TEST(CatalogueTest, OutdoorIdsAreStable) {
  const auto& c = classes::Catalogue::Outdoor();
  EXPECT_EQ(c.Names(), (std::vector<std::string>{"grass", "bushes", "trees", "leaves", "wall",
                                                 "concrete", "pavement", "asphalt"}));
  EXPECT_EQ(c.IdOf("pavement"), classes::outdoor::kPavement);
  for (size_t i = 0; i < c.size(); ++i) EXPECT_EQ(c.classes()[i].id, i);
}

TEST(CatalogueTest, IndoorIdsAreStable) {
  const auto& c = classes::Catalogue::ByName("indoor");
  EXPECT_EQ(c.Names(), (std::vector<std::string>{"floor", "grass", "asphalt", "wood", "sandstone"}));
  EXPECT_EQ(c.IdOf("sandstone"), classes::indoor::kSandstone);
}

TEST(CatalogueTest, BadNamesAndIdsAreClearErrors) {
  try {
    classes::Catalogue::ByName("space");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown class catalogue 'space'"), std::string::npos);
  }
  try {
    classes::Catalogue::Outdoor().IdOf("lava");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown outdoor class 'lava' (valid: grass, bushes"),
              std::string::npos);
  }
  EXPECT_THROW(classes::Catalogue::Indoor().at(5), std::out_of_range);
  EXPECT_FALSE(classes::Catalogue::Outdoor().Contains(classes::kUnknown));
}

}  // namespace
}  // namespace terrain
