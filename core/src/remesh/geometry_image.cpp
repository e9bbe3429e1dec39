#include "uvbrush/remesh/geometry_image.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>
#include <string>

#include "remesh/square_chart.h"
#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/geometry.h"
#include "uvbrush/remesh/requantize.h"

namespace uvbrush {
namespace {

int find(std::vector<int>& p, int x) {
  while (p[x] != x) x = p[x] = p[p[x]];
  return x;
}

}  // namespace

RemeshResult remesh_geometry_image(const TriMesh& mesh, const UvMap& uv, int n) {
  require(n >= kMinGrid && n <= kMaxGrid, "remesh",
          "grid size n must be in [" + std::to_string(kMinGrid) + ", " + std::to_string(kMaxGrid) + "], got " + std::to_string(n));
  const int G = n - 1;
  const long NP = 4L * G;  // perimeter samples
  const detail::SquareChart sc = detail::read_square_chart(mesh, uv, "remesh");
  const Connectivity chart(uv.F_uv, sc.n_wedges);
  const std::vector<int>& vertex_of = sc.vertex_of;
  const std::vector<int>& loop = sc.loop;
  const std::vector<int>& mate = sc.mate;
  const int m = sc.m();
  // Perimeter positions in sample units, unwrapped to increase along the loop.
  std::vector<double> Tu(m + 1);
  for (int p = 0; p <= m; ++p) Tu[p] = sc.T[p] * G;
  for (int p = 0; p < m; ++p)
    if (sc.is_node[p] && std::abs(Tu[p] - std::round(Tu[p])) > 1e-6)
      throw InvalidInput("remesh: cut-node UV (" + std::to_string(uv.uv(loop[p], 0)) + ", " + std::to_string(uv.uv(loop[p], 1)) +
                         ") is not on the " + std::to_string(n) + "x" + std::to_string(n) +
                         " grid; re-quantise the map for this size first (requantize_square_map)");

  RemeshResult out;
  GeometryImage& img = out.image;
  img.n = n;
  img.positions = Eigen::MatrixX3d::Zero(static_cast<Eigen::Index>(n) * n, 3);
  img.normals = Eigen::MatrixX3d::Zero(static_cast<Eigen::Index>(n) * n, 3);
  const Eigen::MatrixX3d FN = face_normals(mesh);
  auto grid_index = [&](long t) {  // perimeter sample -> grid index
    t = ((t % NP) + NP) % NP;
    int i, j;
    if (t <= G) i = static_cast<int>(t), j = 0;
    else if (t <= 2L * G) i = G, j = static_cast<int>(t - G);
    else if (t <= 3L * G) i = static_cast<int>(3L * G - t), j = G;
    else i = 0, j = static_cast<int>(4L * G - t);
    return j * n + i;
  };
  // Face of each loop edge (for perimeter normals).
  std::vector<int> edge_face(m, -1);
  for (int h = 0; h < chart.n_halfedges(); ++h)
    if (chart.is_boundary_halfedge(h)) {
      const int a = chart.from(h);
      for (int p = 0; p < m; ++p)
        if (loop[p] == a && loop[(p + 1) % m] == chart.to(h)) { edge_face[p] = Connectivity::face(h); break; }
    }

  // Boundary samples from the boundary walk.
  std::vector<char> is_perimeter(static_cast<size_t>(n) * n, 0);
  for (int p = 0; p < m; ++p) {
    const double t0 = Tu[p], t1 = Tu[p + 1];
    const Eigen::Vector3d xa = mesh.V.row(vertex_of[loop[p]]), xb = mesh.V.row(vertex_of[loop[(p + 1) % m]]);
    for (long t = static_cast<long>(std::ceil(t0 - 1e-9)); t < t1 - 1e-9; ++t) {
      const double s = std::clamp((t - t0) / (t1 - t0), 0.0, 1.0);
      const int g = grid_index(t);
      img.positions.row(g) = std::abs(t - t0) <= 1e-9 ? xa : Eigen::Vector3d((1 - s) * xa + s * xb);
      img.normals.row(g) = FN.row(edge_face[p]);
      is_perimeter[g] = 1;
    }
  }
  // Mates: copy the samples of the earlier loop edge to its mate, mirrored, so welding is exact.
  std::vector<int> parent(static_cast<size_t>(n) * n);
  std::iota(parent.begin(), parent.end(), 0);
  for (int p = 0; p < m; ++p) {
    const int q = mate[p];
    if (q < 0 || q < p) continue;
    // sample t on edge p <-> t' = Tu[q] + Tu[p + 1] - t on edge q (mirror of the common edge)
    for (long t = static_cast<long>(std::ceil(Tu[p] - 1e-9)); t <= static_cast<long>(std::floor(Tu[p + 1] + 1e-9)); ++t) {
      const double tq = Tu[q] + (Tu[p + 1] - t);
      const long tqi = std::lround(tq);
      if (std::abs(tq - tqi) > 1e-6) continue;  // only grid samples of both sides pair up
      const int a = grid_index(t), b = grid_index(tqi);
      img.positions.row(b) = img.positions.row(a);
      parent[find(parent, std::max(a, b))] = find(parent, std::min(a, b));
    }
  }

  // Interior samples: rasterise every UV triangle over the grid points of its bounding box.
  std::vector<double> best(static_cast<size_t>(n) * n, -std::numeric_limits<double>::infinity());
  std::vector<int> best_face(static_cast<size_t>(n) * n, -1);
  std::vector<Eigen::Vector3d> best_bary(static_cast<size_t>(n) * n);
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const Eigen::Vector2d a = uv.uv.row(uv.F_uv(f, 0)), b = uv.uv.row(uv.F_uv(f, 1)), c = uv.uv.row(uv.F_uv(f, 2));
    const double area = (b - a).x() * (c - a).y() - (c - a).x() * (b - a).y();
    if (!(std::abs(area) > 0)) continue;
    const int i0 = std::max(1, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}) * G))),
              i1 = std::min(G - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}) * G)));
    const int j0 = std::max(1, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}) * G))),
              j1 = std::min(G - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}) * G)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const Eigen::Vector2d q(double(i) / G, double(j) / G);
        const double l0 = ((b - q).x() * (c - q).y() - (c - q).x() * (b - q).y()) / area;
        const double l1 = ((c - q).x() * (a - q).y() - (a - q).x() * (c - q).y()) / area;
        const double l2 = 1 - l0 - l1;
        const double mn = std::min({l0, l1, l2});
        const int g = j * n + i;
        if (mn >= -1e-12 && mn > best[g]) best[g] = mn, best_face[g] = f, best_bary[g] = {l0, l1, l2};
      }
  }
  for (int j = 1; j < G; ++j)
    for (int i = 1; i < G; ++i) {
      const int g = j * n + i;
      if (best_face[g] < 0) {
        // Not covered (fp noise at a shared edge): nearest triangle, barycentrics clamped. A
        // chart that leaves more than a few points uncovered does not tile the square.
        if (++img.fallback_samples > std::max(16, (G - 1) * (G - 1) / 100))
          throw InvalidInput("remesh: the UV chart does not cover the unit square (more than " +
                             std::to_string(img.fallback_samples - 1) + " grid points outside every triangle)");
        const Eigen::Vector2d q(double(i) / G, double(j) / G);
        double dmin = std::numeric_limits<double>::infinity();
        for (int f = 0; f < mesh.n_faces(); ++f) {
          const Eigen::Vector2d a = uv.uv.row(uv.F_uv(f, 0)), b = uv.uv.row(uv.F_uv(f, 1)), c = uv.uv.row(uv.F_uv(f, 2));
          const double d = ((a + b + c) / 3 - q).squaredNorm();
          if (d < dmin) {
            const double area = (b - a).x() * (c - a).y() - (c - a).x() * (b - a).y();
            if (!(std::abs(area) > 0)) continue;
            double l0 = std::max(0.0, ((b - q).x() * (c - q).y() - (c - q).x() * (b - q).y()) / area);
            double l1 = std::max(0.0, ((c - q).x() * (a - q).y() - (a - q).x() * (c - q).y()) / area);
            double l2 = std::max(0.0, 1 - l0 - l1);
            const double s = l0 + l1 + l2;
            dmin = d, best_face[g] = f, best_bary[g] = {l0 / s, l1 / s, l2 / s};
          }
        }
      }
      const int f = best_face[g];
      if (f < 0) throw InvalidInput("remesh: the UV chart has no triangle of positive area near a grid point");
      const Eigen::Vector3d& l = best_bary[g];
      img.positions.row(g) = l(0) * mesh.V.row(mesh.F(f, 0)) + l(1) * mesh.V.row(mesh.F(f, 1)) + l(2) * mesh.V.row(mesh.F(f, 2));
      img.normals.row(g) = FN.row(f);
    }

  // Degree-1 tips: a node whose two loop edges are mates of each other.
  std::vector<long> tips;
  for (int p = 0; p < m; ++p)
    if (mate[(p + m - 1) % m] == p) tips.push_back(std::lround(Tu[p]) % NP);
  out.tips = static_cast<int>(tips.size());
  // Forced diagonals: cell (i, j) -> 0 = a-c, 1 = b-d.
  std::map<int, int> forced;
  for (long t : tips) {
    const int g = grid_index(t), i = g % n, j = g / n;
    const bool corner = (i == 0 || i == G) && (j == 0 || j == G);
    if (corner) {
      // the corner cell's diagonal joins the two welded neighbours
      const int ci = i == 0 ? 0 : G - 1, cj = j == 0 ? 0 : G - 1;
      const bool ac_through_corner = (i == 0 && j == 0) || (i == G && j == G);
      forced[cj * n + ci] = ac_through_corner ? 1 : 0;
      continue;
    }
    // the two cells next to the tip are split by the diagonal through the tip
    for (int ci : {i - 1, i})
      for (int cj : {j - 1, j}) {
        if (ci < 0 || cj < 0 || ci >= G || cj >= G) continue;
        const bool tip_is_a_or_c = (ci == i && cj == j) || (ci + 1 == i && cj + 1 == j);
        forced[cj * n + ci] = tip_is_a_or_c ? 0 : 1;
      }
  }

  // Raw grid mesh.
  out.raw.V = img.positions;
  out.raw.F.resize(2L * G * G, 3);
  int nf = 0;
  for (int j = 0; j < G; ++j)
    for (int i = 0; i < G; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
      int diag;
      const auto it = forced.find(a);
      if (it != forced.end()) {
        diag = it->second;
      } else {
        const double ac = (img.positions.row(a) - img.positions.row(c)).squaredNorm();
        const double bd = (img.positions.row(b) - img.positions.row(d)).squaredNorm();
        diag = bd < ac ? 1 : 0;
      }
      if (diag == 0) out.raw.F.row(nf++) << a, b, c, out.raw.F.row(nf++) << a, c, d;
      else out.raw.F.row(nf++) << a, b, d, out.raw.F.row(nf++) << b, c, d;
    }

  // Stitch: weld mates, drop faces that repeat a vertex, compact.
  std::vector<int> rep(static_cast<size_t>(n) * n);
  for (int g = 0; g < n * n; ++g) rep[g] = find(parent, g);
  std::vector<int> new_index(static_cast<size_t>(n) * n, -1);
  std::vector<Eigen::Vector3i> faces, grid_corners;  // welded samples; the samples the corners came from
  faces.reserve(out.raw.F.rows());
  grid_corners.reserve(out.raw.F.rows());
  for (Eigen::Index f = 0; f < out.raw.F.rows(); ++f) {
    const int a = rep[out.raw.F(f, 0)], b = rep[out.raw.F(f, 1)], c = rep[out.raw.F(f, 2)];
    if (a == b || b == c || a == c) { ++out.dropped_faces; continue; }
    faces.emplace_back(a, b, c);
    grid_corners.emplace_back(out.raw.F.row(f).transpose());
  }
  int nv = 0;
  for (const auto& t : faces)
    for (int k = 0; k < 3; ++k)
      if (new_index[t(k)] < 0) new_index[t(k)] = nv++;
  out.stitched.V.resize(nv, 3);
  for (int g = 0; g < n * n; ++g)
    if (new_index[g] >= 0) out.stitched.V.row(new_index[g]) = img.positions.row(g);
  out.stitched.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    out.stitched.F.row(static_cast<Eigen::Index>(f)) << new_index[faces[f](0)], new_index[faces[f](1)], new_index[faces[f](2)];
  // Grid UVs per corner: a welded seam sample keeps one UV per side of the cut.
  std::vector<int> uv_index(static_cast<size_t>(n) * n, -1);
  int nuv = 0;
  for (const auto& t : grid_corners)
    for (int k = 0; k < 3; ++k)
      if (uv_index[t(k)] < 0) uv_index[t(k)] = nuv++;
  out.stitched_uv.uv.resize(nuv, 2);
  for (int g = 0; g < n * n; ++g)
    if (uv_index[g] >= 0) out.stitched_uv.uv.row(uv_index[g]) << double(g % n) / (n - 1), double(g / n) / (n - 1);
  out.stitched_uv.F_uv.resize(static_cast<Eigen::Index>(grid_corners.size()), 3);
  for (size_t f = 0; f < grid_corners.size(); ++f)
    for (int k = 0; k < 3; ++k) out.stitched_uv.F_uv(static_cast<Eigen::Index>(f), k) = uv_index[grid_corners[f](k)];
  (void)is_perimeter;
  return out;
}

}  // namespace uvbrush
