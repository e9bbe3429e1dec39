#include "uvbrush/assist/regions.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/geometry.h"

namespace uvbrush {

void check_group_name(const std::string& name) {
  if (name.empty() || name.size() > 200)
    throw InvalidInput("selection: a group name must have 1 to 200 characters, got " + std::to_string(name.size()));
  for (unsigned char ch : name)
    if (ch < 0x20 || ch == 0x7f) throw InvalidInput("selection: group name '" + name.substr(0, 40) + "' has a control character");
  if (name == "adjust") throw InvalidInput("selection: 'adjust' cannot name a group (reports use it for the R_a faces in no group)");
}

std::vector<Region> region_labels(const RegionSets& sets, int n_faces, int* n_both) {
  std::vector<Region> labels(n_faces, Region::None);
  auto check = [&](int f, const char* which) {
    if (f < 0 || f >= n_faces)
      throw InvalidInput(std::string("selection: ") + which + " face id " + std::to_string(f) + " out of range [0, " +
                         std::to_string(n_faces) + ")");
  };
  for (int f : sets.adjust) check(f, "adjust"), labels[f] = Region::Adjust;
  for (const AdjustGroup& g : sets.groups)
    for (int f : g.faces) check(f, "group"), labels[f] = Region::Adjust;
  int both = 0;
  for (int f : sets.fixed) {
    check(f, "fixed");
    if (labels[f] == Region::Adjust) ++both;
    labels[f] = Region::Fixed;
  }
  if (n_both) *n_both = both;
  return labels;
}

std::vector<int> faces_at_sharp_edges(const TriMesh& mesh, const Connectivity& conn, double angle_deg) {
  require(angle_deg >= 0 && angle_deg <= 180, "faces_at_sharp_edges", "angle must be in [0, 180] degrees");
  std::vector<char> mark(mesh.n_faces(), 0);
  for (int e : sharp_edges(mesh, conn, angle_deg * std::numbers::pi / 180)) {
    const int h = conn.edge_halfedge(e);
    mark[Connectivity::face(h)] = 1;
    if (conn.opposite(h) >= 0) mark[Connectivity::face(conn.opposite(h))] = 1;
  }
  std::vector<int> out;
  for (int f = 0; f < mesh.n_faces(); ++f)
    if (mark[f]) out.push_back(f);
  return out;
}

std::vector<int> faces_in_sphere(const TriMesh& mesh, const Eigen::Vector3d& center, double radius) {
  require(radius > 0 && std::isfinite(radius) && center.allFinite(), "faces_in_sphere", "need a finite centre and radius > 0");
  std::vector<int> out;
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const Eigen::Vector3d c = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))) / 3;
    if ((c - center).norm() <= radius) out.push_back(f);
  }
  return out;
}

std::vector<int> grow_faces(const TriMesh& mesh, const std::vector<int>& faces, int rings) {
  require(rings >= 0, "grow_faces", "rings must be >= 0");
  std::vector<char> in(mesh.n_faces(), 0), vmark(mesh.n_vertices(), 0);
  for (int f : faces) in[f] = 1;
  for (int r = 0; r < rings; ++r) {
    std::fill(vmark.begin(), vmark.end(), 0);
    for (int f = 0; f < mesh.n_faces(); ++f)
      if (in[f]) vmark[mesh.F(f, 0)] = vmark[mesh.F(f, 1)] = vmark[mesh.F(f, 2)] = 1;
    bool grew = false;
    for (int f = 0; f < mesh.n_faces(); ++f)
      if (!in[f] && (vmark[mesh.F(f, 0)] || vmark[mesh.F(f, 1)] || vmark[mesh.F(f, 2)])) in[f] = 1, grew = true;
    if (!grew) break;  // the component is covered
  }
  std::vector<int> out;
  for (int f = 0; f < mesh.n_faces(); ++f)
    if (in[f]) out.push_back(f);
  return out;
}

Eigen::VectorXd face_weights(const TriMesh& mesh, const Connectivity& conn, const std::vector<Region>& labels,
                             double strength, int n_input_vertices) {
  require(static_cast<int>(labels.size()) == mesh.n_faces(), "face_weights", "need one label per face");
  require(strength > 0 && std::isfinite(strength), "face_weights", "strength must be > 0");
  const Eigen::VectorXd K = angle_defect(mesh, conn);
  const double log_v =
      std::log(static_cast<double>(n_input_vertices > 0 ? n_input_vertices : conn.n_referenced_vertices()));
  Eigen::VectorXd w = Eigen::VectorXd::Ones(mesh.n_faces());
  for (int f = 0; f < mesh.n_faces(); ++f)
    if (labels[f] == Region::Adjust)
      w(f) = strength * log_v * std::max(1.0, K(mesh.F(f, 0)) + K(mesh.F(f, 1)) + K(mesh.F(f, 2)));
  return w;
}

}  // namespace uvbrush
