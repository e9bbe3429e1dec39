#pragma once

#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <vector>

#include "uvbrush/assist/regions.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::cli {

/// The region flags shared by `assist`, `run` and `render`: --selection, --labels,
/// --adjust-labels, --fixed-labels, --adjust-sharp, --adjust-sphere, --fixed-sphere,
/// --group-sphere, --grow, and the seam controls --seams, --seams-avoid-adjust.
struct RegionArgs {
  std::string selection, labels, seams;
  bool seams_avoid_adjust = false;
  std::vector<int> adjust_labels, fixed_labels;
  std::vector<std::string> adjust_spheres, fixed_spheres, group_spheres;
  double adjust_sharp = -1;
  int grow = 0;

  void add_to(CLI::App* cmd);
  bool given() const;
  /// Face sets as ids of the mesh as loaded (selectors run on the project's repaired mesh and are
  /// mapped back). Throws InvalidInput / IoError with the user's problem in one line.
  RegionSets resolve(const Project& project) const;
};

}  // namespace uvbrush::cli
