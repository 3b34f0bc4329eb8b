// terrain compare: a grid folder against a ground-truth folder (both in the raster exchange
// format, e.g. `terrain grid` or terrain-grid --export output against a dataset's gt/):
// coverage, height RMSE, fraction within a tolerance, label agreement, per class.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "subcommands.h"
#include "terrain/core/command_line.h"
#include "terrain/raster/raster.h"

namespace terrain {
namespace cli {

namespace {

// Median of |v| (NaN for none); v is reordered.
double MedianAbs(std::vector<float>& v) {
  if (v.empty()) return std::nan("");
  for (float& x : v) x = std::abs(x);
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

struct ClassTally {
  size_t observed = 0, within = 0, above = 0, below = 0, labelled = 0, agree = 0;
  size_t same_labelled = 0, same_agree = 0;  // labelled cells where the grid shows the truth's surface
  std::vector<float> errors;  // grid - truth [m]
};

}  // namespace

int RunCompare(int argc, const char* const* argv) {
  CommandLine cli(argv[0], "Compares a grid folder with a ground-truth folder (raster exchange format): "
                           "coverage, height RMSE, cells within a tolerance, label agreement; per class "
                           "and over the ground classes.");
  cli.AddOption("grid", "DIR", "grid folder to evaluate");
  cli.AddOption("truth", "DIR", "ground-truth folder (e.g. a simulator dataset's gt/)");
  cli.AddOption("tolerance", "M", "height tolerance [m]", "0.02");
  cli.AddOption("ground-classes", "LIST", "comma-separated class names of the walkable ground (names the folders "
                "do not use are ignored)", "grass,leaves,concrete,pavement,asphalt,floor,wood,sandstone");
  cli.AddOption("cut", "M", "label agreement on the same surface: leave out cells whose true surface is more than "
                "this above the grid's (a canopy or the top of an object the grid cuts at the robot's "
                "height: the grid shows what is under it) [m]", "0.15");
  cli.AddFlag("json", "print JSON instead of text");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const raster::RasterGrid grid = raster::ReadRaster(cli.Get("grid"));
  const raster::RasterGrid truth = raster::ReadRaster(cli.Get("truth"));
  if (grid.classes != truth.classes) throw std::invalid_argument("the two folders use different class lists");
  const double tolerance = cli.GetDouble("tolerance");
  if (!(tolerance >= 0)) throw std::invalid_argument("--tolerance must be >= 0");
  const double cut = cli.GetDouble("cut");
  if (!(cut >= 0)) throw std::invalid_argument("--cut must be >= 0");
  std::set<std::string> ground_names;
  {
    std::stringstream list(cli.Get("ground-classes"));
    std::string name;
    while (std::getline(list, name, ',')) {
      if (!name.empty()) ground_names.insert(name);
    }
  }
  size_t truth_known = 0, observed = 0, within = 0, labelled = 0, agree = 0, same_labelled = 0, same_agree = 0;
  double sum_sq = 0;
  std::map<int, ClassTally> per_class;  // ground-truth class -> tally
  for (int row = 0; row < truth.height; ++row) {
    for (int col = 0; col < truth.width; ++col) {
      const raster::Cell tc{row, col};
      const float th = truth.HeightAt(tc);
      if (std::isnan(th)) continue;
      ++truth_known;
      const raster::Cell gc = grid.CellAt(truth.CentreX(col), truth.CentreY(row));
      if (!grid.Contains(gc)) continue;
      const float gh = grid.HeightAt(gc);
      if (std::isnan(gh)) continue;
      ++observed;
      const double e = static_cast<double>(gh) - th;
      sum_sq += e * e;
      const bool ok = std::abs(e) <= tolerance;
      within += ok;
      ClassTally& pc = per_class[truth.ClassAt(tc)];
      ++pc.observed;
      pc.within += ok;
      pc.above += e > tolerance;
      pc.below += e < -tolerance;
      pc.errors.push_back(static_cast<float>(e));
      const uint8_t gl = grid.ClassAt(gc), tl = truth.ClassAt(tc);
      if (gl != 255 && tl != 255) {
        ++labelled;
        agree += gl == tl;
        ++pc.labelled;
        pc.agree += gl == tl;
        if (th - gh <= cut) {
          ++same_labelled;
          same_agree += gl == tl;
          ++pc.same_labelled;
          pc.same_agree += gl == tl;
        }
      }
    }
  }
  const auto frac = [](size_t a, size_t b) { return b ? static_cast<double>(a) / b : 0.0; };
  const auto name_of = [&](int c) {
    return c < static_cast<int>(truth.classes.size()) ? truth.classes[static_cast<size_t>(c)] : std::string("unknown");
  };
  nlohmann::ordered_json j;
  j["truth_cells"] = truth_known;
  j["observed_cells"] = observed;
  j["coverage"] = frac(observed, truth_known);
  j["height_rmse_m"] = observed ? std::sqrt(sum_sq / observed) : 0.0;
  j["within_tolerance"] = frac(within, observed);
  j["tolerance_m"] = tolerance;
  j["labelled_cells"] = labelled;
  j["label_agreement"] = frac(agree, labelled);
  // Labelled cells where the grid shows the surface the truth labels (its surface at most
  // --cut above the grid's): under a tree's canopy the truth says "trees" and the grid, cut at
  // the robot's height, shows the grass under it.
  j["cut_m"] = cut;
  j["same_surface_labelled_cells"] = same_labelled;
  j["label_agreement_same_surface"] = frac(same_agree, same_labelled);
  // Per ground-truth class: observed cells, the fraction within the tolerance (and above /
  // below it), the median |error|; labelled cells (grid label known) and the fraction of them
  // whose label agrees (label_agreement, as the global figure), and agreeing cells over all
  // observed ones (label_agreement_observed: unlabelled cells count as wrong).
  nlohmann::ordered_json classes = nlohmann::ordered_json::object();
  ClassTally ground;
  std::vector<std::string> ground_used;
  for (auto& [c, v] : per_class) {
    const std::string name = name_of(c);
    classes[name] = {{"cells", v.observed},
                     {"within_tolerance", frac(v.within, v.observed)},
                     {"above_tolerance", frac(v.above, v.observed)},
                     {"below_tolerance", frac(v.below, v.observed)},
                     {"median_abs_error_m", MedianAbs(v.errors)},
                     {"labelled_cells", v.labelled},
                     {"label_agreement", frac(v.agree, v.labelled)},
                     {"label_agreement_observed", frac(v.agree, v.observed)},
                     {"same_surface_labelled_cells", v.same_labelled},
                     {"label_agreement_same_surface", frac(v.same_agree, v.same_labelled)}};
    if (ground_names.count(name) == 0) continue;
    ground_used.push_back(name);
    ground.observed += v.observed;
    ground.within += v.within;
    ground.above += v.above;
    ground.below += v.below;
    ground.labelled += v.labelled;
    ground.agree += v.agree;
    ground.same_labelled += v.same_labelled;
    ground.same_agree += v.same_agree;
  }
  j["per_class"] = classes;
  // The walkable ground classes together (acceptance target: >= 95 % within 2 cm on whole walks).
  j["ground"] = {{"classes", ground_used},
                 {"cells", ground.observed},
                 {"within_tolerance", frac(ground.within, ground.observed)},
                 {"above_tolerance", frac(ground.above, ground.observed)},
                 {"below_tolerance", frac(ground.below, ground.observed)},
                 {"labelled_cells", ground.labelled},
                 {"label_agreement", frac(ground.agree, ground.labelled)},
                 {"label_agreement_same_surface", frac(ground.same_agree, ground.same_labelled)}};
  if (cli.Flag("json")) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("coverage %.1f %% of %zu ground-truth cells; height RMSE %.4f m, %.1f %% within %.3f m; "
              "labels agree on %.1f %% of %zu labelled cells\n",
              100 * frac(observed, truth_known), truth_known, j["height_rmse_m"].get<double>(),
              100 * frac(within, observed), tolerance, 100 * frac(agree, labelled), labelled);
  std::printf("  labels agree on %.1f %% of the %zu labelled cells where the grid shows the truth's surface "
              "(truth at most %.2f m above it)\n",
              100 * frac(same_agree, same_labelled), same_labelled, cut);
  std::printf("  ground     %8zu cells  %5.1f %% within  (%.1f %% above, %.1f %% below)  %5.1f %% labels agree\n",
              ground.observed, 100 * frac(ground.within, ground.observed), 100 * frac(ground.above, ground.observed),
              100 * frac(ground.below, ground.observed), 100 * frac(ground.agree, ground.labelled));
  for (const auto& [name, v] : classes.items()) {
    std::printf("  %-10s %8zu cells  %5.1f %% within  median |error| %5.1f mm  %5.1f %% labels agree (of %zu "
                "labelled), %5.1f %% on the same surface (of %zu)\n",
                name.c_str(), v["cells"].get<size_t>(), 100 * v["within_tolerance"].get<double>(),
                1000 * v["median_abs_error_m"].get<double>(), 100 * v["label_agreement"].get<double>(),
                v["labelled_cells"].get<size_t>(), 100 * v["label_agreement_same_surface"].get<double>(),
                v["same_surface_labelled_cells"].get<size_t>());
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
