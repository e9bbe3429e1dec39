#include "remesh/square_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>

#include "uvbrush/errors.h"

namespace uvbrush::detail {

double perimeter_coordinate(double u, double v) {
  const double eps = 1e-9;
  if (v <= eps && u < 1 - eps) return std::max(0.0, u);
  if (u >= 1 - eps && v < 1 - eps) return 1 + std::max(0.0, v);
  if (v >= 1 - eps && u > eps) return 2 + (1 - std::min(1.0, u));
  return 3 + (1 - std::min(1.0, v));
}

Eigen::Vector2d perimeter_point(double t) {
  t = std::fmod(t, 4.0);
  if (t < 0) t += 4;
  if (t <= 1) return {t, 0};
  if (t <= 2) return {1, t - 1};
  if (t <= 3) return {3 - t, 1};
  return {0, 4 - t};
}

SquareChart read_square_chart(const TriMesh& mesh, const UvMap& uv, const char* where) {
  require(uv.F_uv.rows() == mesh.F.rows(), where, "UV faces and mesh faces differ in number");
  SquareChart c;
  c.n_wedges = static_cast<int>(uv.uv.rows());
  for (int w = 0; w < c.n_wedges; ++w)
    if (!uv.uv.row(w).allFinite() || uv.uv.row(w).minCoeff() < -1e-9 || uv.uv.row(w).maxCoeff() > 1 + 1e-9)
      throw InvalidInput(std::string(where) + ": UV " + std::to_string(w) +
                         " lies outside the unit square (expected a square map from uvbrush)");
  const Connectivity chart(uv.F_uv, c.n_wedges);
  require(chart.is_disk(), where,
          "the UV map is not one disk chart (" + std::to_string(chart.n_components()) + " chart(s), " +
              std::to_string(chart.n_boundary_loops()) + " boundary loop(s))");
  c.vertex_of.assign(c.n_wedges, -1);
  for (int f = 0; f < mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) c.vertex_of[uv.F_uv(f, k)] = mesh.F(f, k);
  c.loop = chart.boundary_loops()[0];
  const int m = c.m();

  // Seam structure: loop edges keyed by their 3D edge; mates share a key.
  auto key = [&](int p) {
    const int a = c.vertex_of[c.loop[p % m]], b = c.vertex_of[c.loop[(p + 1) % m]];
    return std::uint64_t(std::min(a, b)) << 32 | std::uint64_t(std::max(a, b));
  };
  std::map<std::uint64_t, std::vector<int>> uses;
  for (int p = 0; p < m; ++p) uses[key(p)].push_back(p);
  c.mate.assign(m, -1);
  std::map<int, int> seam_degree;
  for (const auto& [k, ps] : uses) {
    ++seam_degree[static_cast<int>(k >> 32)], ++seam_degree[static_cast<int>(k & 0xffffffffu)];
    require(ps.size() <= 2, where, "a 3D edge appears more than twice on the chart boundary");
    if (ps.size() == 2) c.mate[ps[0]] = ps[1], c.mate[ps[1]] = ps[0];
  }
  c.T.resize(m + 1);
  for (int p = 0; p < m; ++p) {
    const double u = uv.uv(c.loop[p], 0), v = uv.uv(c.loop[p], 1);
    require(std::min({u, 1 - u, v, 1 - v}) <= 1e-9, where, "a boundary UV is not on the unit square's perimeter");
    c.T[p] = perimeter_coordinate(u, v);
    if (p > 0)
      while (c.T[p] < c.T[p - 1] - 1e-12) c.T[p] += 4;
  }
  c.T[m] = c.T[0] + 4;
  require(c.T[m - 1] <= c.T[m] + 1e-12, where, "boundary UVs do not run once around the square");

  c.is_node.assign(m, 0);
  for (int p = 0; p < m; ++p) {
    const double u = uv.uv(c.loop[p], 0), v = uv.uv(c.loop[p], 1);
    const bool corner = (u <= 1e-12 || u >= 1 - 1e-12) && (v <= 1e-12 || v >= 1 - 1e-12);
    c.is_node[p] = corner || seam_degree[c.vertex_of[c.loop[p]]] != 2;
  }
  // Closure: the mate copy of a node is a node (a corner promoted inside a path splits its mate).
  for (bool changed = true; changed;) {
    changed = false;
    for (int p = 0; p < m; ++p) {
      if (!c.is_node[p]) continue;
      const int out = c.mate[p], in = c.mate[(p + m - 1) % m];
      for (const int q : {out >= 0 ? (out + 1) % m : -1, in})
        if (q >= 0 && !c.is_node[q]) c.is_node[q] = 1, changed = true;
    }
  }
  return c;
}

}  // namespace uvbrush::detail
