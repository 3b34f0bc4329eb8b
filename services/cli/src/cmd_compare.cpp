// terrain compare: a grid folder against a ground-truth folder (both in the raster exchange
// format, e.g. `terrain grid` or terrain-grid --export output against a dataset's gt/):
// coverage, height RMSE, fraction within a tolerance, label agreement, per class.
#include <cmath>
#include <iostream>
#include <map>

#include <nlohmann/json.hpp>

#include "subcommands.h"
#include "terrain/core/command_line.h"
#include "terrain/raster/raster.h"

namespace terrain {
namespace cli {

int RunCompare(int argc, const char* const* argv) {
  CommandLine cli(argv[0], "Compares a grid folder with a ground-truth folder (raster exchange format): "
                           "coverage, height RMSE, cells within a tolerance, label agreement.");
  cli.AddOption("grid", "DIR", "grid folder to evaluate");
  cli.AddOption("truth", "DIR", "ground-truth folder (e.g. a simulator dataset's gt/)");
  cli.AddOption("tolerance", "M", "height tolerance [m]", "0.02");
  cli.AddFlag("json", "print JSON instead of text");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const raster::RasterGrid grid = raster::ReadRaster(cli.Get("grid"));
  const raster::RasterGrid truth = raster::ReadRaster(cli.Get("truth"));
  if (grid.classes != truth.classes) throw std::invalid_argument("the two folders use different class lists");
  const double tolerance = cli.GetDouble("tolerance");
  size_t truth_known = 0, observed = 0, within = 0, labelled = 0, agree = 0;
  double sum_sq = 0;
  std::map<int, std::array<size_t, 3>> per_class;  // gt class -> observed, within, label agrees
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
      auto& pc = per_class[truth.ClassAt(tc)];
      ++pc[0];
      pc[1] += ok;
      const uint8_t gl = grid.ClassAt(gc), tl = truth.ClassAt(tc);
      if (gl != 255 && tl != 255) {
        ++labelled;
        agree += gl == tl;
        pc[2] += gl == tl;
      }
    }
  }
  const auto frac = [](size_t a, size_t b) { return b ? static_cast<double>(a) / b : 0.0; };
  nlohmann::ordered_json j;
  j["truth_cells"] = truth_known;
  j["observed_cells"] = observed;
  j["coverage"] = frac(observed, truth_known);
  j["height_rmse_m"] = observed ? std::sqrt(sum_sq / observed) : 0.0;
  j["within_tolerance"] = frac(within, observed);
  j["tolerance_m"] = tolerance;
  j["labelled_cells"] = labelled;
  j["label_agreement"] = frac(agree, labelled);
  nlohmann::ordered_json classes = nlohmann::ordered_json::object();
  for (const auto& [c, v] : per_class) {
    const std::string name = c < static_cast<int>(truth.classes.size()) ? truth.classes[static_cast<size_t>(c)] : "unknown";
    classes[name] = {{"cells", v[0]}, {"within_tolerance", frac(v[1], v[0])}, {"label_agreement", frac(v[2], v[0])}};
  }
  j["per_class"] = classes;
  if (cli.Flag("json")) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("coverage %.1f %% of %zu ground-truth cells; height RMSE %.4f m, %.1f %% within %.3f m; "
              "labels agree on %.1f %% of %zu labelled cells\n",
              100 * frac(observed, truth_known), truth_known, j["height_rmse_m"].get<double>(),
              100 * frac(within, observed), tolerance, 100 * frac(agree, labelled), labelled);
  for (const auto& [name, v] : classes.items()) {
    std::printf("  %-10s %8zu cells  %5.1f %% within  %5.1f %% labels agree\n", name.c_str(),
                v["cells"].get<size_t>(), 100 * v["within_tolerance"].get<double>(),
                100 * v["label_agreement"].get<double>());
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
