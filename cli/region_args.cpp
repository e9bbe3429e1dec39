#include "region_args.h"

#include "common.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "uvbrush/errors.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/connectivity.h"

namespace uvbrush::cli {
namespace {

Eigen::Vector4d parse_sphere(const std::string& s, const char* flag) {
  std::stringstream ss(s);
  Eigen::Vector4d v;
  char c1 = 0, c2 = 0, c3 = 0;
  char extra = 0;
  if (!(ss >> v(0) >> c1 >> v(1) >> c2 >> v(2) >> c3 >> v(3)) || c1 != ',' || c2 != ',' || c3 != ',' || !v.allFinite() ||
      v(3) <= 0 || (ss >> extra))
    throw InvalidOption(std::string(flag) + ": expected x,y,z,r with r > 0, got '" + s + "'");
  return v;
}

// NAME:RATIO:x,y,z,r (RATIO 0: no target).
AdjustGroup parse_group_sphere(const std::string& s, Eigen::Vector4d* ball) {
  const size_t a = s.find(':'), b = a == std::string::npos ? a : s.find(':', a + 1);
  const auto bad = [&] { return InvalidOption("--group-sphere: expected NAME:RATIO:x,y,z,r (RATIO 0, or in [1.01, 100]), got '" + s + "'"); };
  if (b == std::string::npos || a == 0) throw bad();
  AdjustGroup g;
  g.name = s.substr(0, a);
  check_group_name(g.name);
  std::stringstream rs(s.substr(a + 1, b - a - 1));
  char rest = 0;
  if (!(rs >> g.adjust_ratio) || (rs >> rest) || !std::isfinite(g.adjust_ratio) || !(g.adjust_ratio == 0 || (g.adjust_ratio >= 1.01 && g.adjust_ratio <= 100)))
    throw bad();
  *ball = parse_sphere(s.substr(b + 1), "--group-sphere");
  return g;
}

}  // namespace

void RegionArgs::add_to(CLI::App* cmd) {
  cmd->add_option("--selection", selection, "selection JSON {\"adjust\": [face ids], \"fixed\": [face ids]}");
  cmd->add_option("--labels", labels, "per-vertex label file (.dmat); a face is in a region when all its vertices are");
  cmd->add_option("--adjust-labels", adjust_labels, "labels that mean R_a (default: every other label >= 0)")->delimiter(',');
  cmd->add_option("--fixed-labels", fixed_labels, "labels that mean R_f")->delimiter(',');
  cmd->add_option("--adjust-sharp", adjust_sharp, "R_a += faces at edges whose normals turn by more than DEG degrees")
      ->check(finite_range(0, 180));
  cmd->add_option("--adjust-sphere", adjust_spheres, "R_a += faces with centroid in the ball x,y,z,r (repeatable)");
  cmd->add_option("--fixed-sphere", fixed_spheres, "R_f += faces with centroid in the ball x,y,z,r (repeatable)");
  cmd->add_option("--group-sphere", group_spheres,
                  "a named part of R_a with its own target ratio: NAME:RATIO:x,y,z,r, the faces with centroid in the "
                  "ball (RATIO 0: no target; repeatable)");
  cmd->add_option("--grow", grow, "grow R_a by K rings of faces")->check(CLI::Range(0, 1000));
  cmd->add_option("--seams", seams,
                  "seam JSON {\"seams\": [[v0, v1], ...], \"no_seam\": [face ids]}: edges (or shortest edge paths) the cut "
                  "must contain, faces it keeps off");
  cmd->add_flag("--seams-avoid-adjust", seams_avoid_adjust, "keep the cut off the R_a faces where the topology allows");
}

bool RegionArgs::given() const {
  return !selection.empty() || !labels.empty() || adjust_sharp >= 0 || !adjust_spheres.empty() || !fixed_spheres.empty() ||
         !group_spheres.empty();
}

RegionSets RegionArgs::resolve(const Project& project) const {
  const TriMesh& mesh = project.mesh();
  if (labels.empty() && (!adjust_labels.empty() || !fixed_labels.empty()))
    throw InvalidOption(std::string(adjust_labels.empty() ? "--fixed-labels" : "--adjust-labels") + " needs --labels FILE");
  RegionSets sets;  // input-as-loaded face ids
  auto add_prepared = [&](const std::vector<int>& faces, std::vector<int>& to) {
    const std::vector<int> ids = project.input_faces_of(faces);
    to.insert(to.end(), ids.begin(), ids.end());
  };
  if (!selection.empty()) {
    sets = io::read_selection(selection);
    project.check_regions(sets);
  }
  if (!labels.empty()) {
    for (int l : adjust_labels)
      if (std::find(fixed_labels.begin(), fixed_labels.end(), l) != fixed_labels.end())
        throw InvalidOption("label " + std::to_string(l) + " is in both --adjust-labels and --fixed-labels");
    const std::vector<int> vl = io::read_vertex_labels(labels, mesh.n_vertices());
    for (const std::vector<int>* list : {&adjust_labels, &fixed_labels})
      for (int l : *list)
        if (std::find(vl.begin(), vl.end(), l) == vl.end())
          throw InvalidOption("label " + std::to_string(l) + " (" + (list == &adjust_labels ? "--adjust-labels" : "--fixed-labels") +
                              ") is on no vertex of " + labels);
    std::vector<int> adjust = adjust_labels;
    if (adjust.empty())
      for (int l : vl)
        if (l >= 0 && std::find(adjust.begin(), adjust.end(), l) == adjust.end() &&
            std::find(fixed_labels.begin(), fixed_labels.end(), l) == fixed_labels.end())
          adjust.push_back(l);
    const RegionSets s = io::sets_from_vertex_labels(mesh, vl, adjust, fixed_labels);
    add_prepared(s.adjust, sets.adjust);
    add_prepared(s.fixed, sets.fixed);
  }
  if (adjust_sharp >= 0) {
    const std::vector<int> ids = project.sharp_faces(adjust_sharp);
    sets.adjust.insert(sets.adjust.end(), ids.begin(), ids.end());
  }
  for (const std::string& s : adjust_spheres) {
    const Eigen::Vector4d b = parse_sphere(s, "--adjust-sphere");
    const std::vector<int> ids = project.sphere_faces(b.head<3>(), b(3));
    sets.adjust.insert(sets.adjust.end(), ids.begin(), ids.end());
  }
  for (const std::string& s : fixed_spheres) {
    const Eigen::Vector4d b = parse_sphere(s, "--fixed-sphere");
    const std::vector<int> ids = project.sphere_faces(b.head<3>(), b(3));
    sets.fixed.insert(sets.fixed.end(), ids.begin(), ids.end());
  }
  for (const std::string& s : group_spheres) {
    Eigen::Vector4d b;
    AdjustGroup g = parse_group_sphere(s, &b);
    g.faces = project.sphere_faces(b.head<3>(), b(3));
    for (const AdjustGroup& other : sets.groups)
      if (other.name == g.name) throw InvalidInput("--group-sphere: two groups are named '" + g.name + "'");
    sets.adjust.insert(sets.adjust.end(), g.faces.begin(), g.faces.end());
    sets.groups.push_back(std::move(g));
  }
  if (grow > 0) sets.adjust = project.grown_faces(sets.adjust, grow);
  if (!seams.empty()) {
    const RegionSets s = io::read_selection(seams);
    sets.seams.insert(sets.seams.end(), s.seams.begin(), s.seams.end());
    sets.no_seam.insert(sets.no_seam.end(), s.no_seam.begin(), s.no_seam.end());
    project.check_regions({s.no_seam, {}});
  }
  if (seams_avoid_adjust) sets.seams_avoid_adjust = true;
  return sets;
}

}  // namespace uvbrush::cli
