// terrain-octomap-only-reader FILE: reads an OctoMap file with OctoMap alone (this program links
// nothing of the project), as octovis or any other OctoMap program would, and prints one JSON
// line: {"type", "resolution", "leaves", "occupied", "occupied_voxels", "coloured", "mean_rgb":
// [r, g, b]} ("occupied": occupied leaves; "occupied_voxels": the finest-resolution voxels they
// cover, which pruning does not change; mean colour over the occupied leaves of a ColorOcTree;
// "coloured": those whose colour is not OctoMap's default white). .bt files are read with
// OcTree::readBinary, others with AbstractOcTree::read. Exit 1 with a message when OctoMap cannot
// read the file.
#include <iostream>
#include <memory>
#include <string>

#include <octomap/AbstractOcTree.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

namespace {

template <class Tree>
void Count(const Tree& tree, size_t* leaves, size_t* occupied, size_t* occupied_voxels) {
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    ++*leaves;
    if (!tree.isNodeOccupied(*it)) continue;
    ++*occupied;
    *occupied_voxels += size_t{1} << (3 * (tree.getTreeDepth() - it.getDepth()));
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " FILE.ot|FILE.bt\n";
    return 2;
  }
  const std::string path = argv[1];
  size_t leaves = 0, occupied = 0, occupied_voxels = 0, coloured = 0;
  double sum[3] = {0, 0, 0};
  std::string type;
  double resolution = 0;
  if (path.size() > 3 && path.compare(path.size() - 3, 3, ".bt") == 0) {
    octomap::OcTree tree(0.1);
    if (!tree.readBinary(path)) {
      std::cerr << "OctoMap cannot read " << path << "\n";
      return 1;
    }
    type = tree.getTreeType();
    resolution = tree.getResolution();
    Count(tree, &leaves, &occupied, &occupied_voxels);
  } else {
    std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(path));
    if (!tree) {
      std::cerr << "OctoMap cannot read " << path << "\n";
      return 1;
    }
    type = tree->getTreeType();
    resolution = tree->getResolution();
    if (const auto* colour = dynamic_cast<const octomap::ColorOcTree*>(tree.get())) {
      Count(*colour, &leaves, &occupied, &occupied_voxels);
      for (auto it = colour->begin_leafs(), end = colour->end_leafs(); it != end; ++it) {
        if (!colour->isNodeOccupied(*it)) continue;
        const octomap::ColorOcTreeNode::Color c = it->getColor();
        if (!(c.r == 255 && c.g == 255 && c.b == 255)) ++coloured;
        sum[0] += c.r;
        sum[1] += c.g;
        sum[2] += c.b;
      }
    } else if (const auto* plain = dynamic_cast<const octomap::OcTree*>(tree.get())) {
      Count(*plain, &leaves, &occupied, &occupied_voxels);
    }
  }
  const double n = occupied > 0 ? static_cast<double>(occupied) : 1.0;
  std::cout.precision(12);
  std::cout << "{\"type\": \"" << type << "\", \"resolution\": " << resolution
            << ", \"leaves\": " << leaves << ", \"occupied\": " << occupied
            << ", \"occupied_voxels\": " << occupied_voxels << ", \"coloured\": " << coloured
            << ", \"mean_rgb\": [" << sum[0] / n << ", " << sum[1] / n << ", " << sum[2] / n << "]}"
            << std::endl;
  return 0;
}
