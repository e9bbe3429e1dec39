#include "uvbrush/metrics/hausdorff.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/geometry.h"

namespace uvbrush {
namespace {

using K = CGAL::Simple_cartesian<double>;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

struct Samples {
  std::vector<Eigen::Vector3d> points;  // vertices and edge samples first, then area samples
  size_t first_area = 0;
};

// Metro's sampling: every vertex, points along every edge (about a tenth of the budget, by
// length), and area-uniform points on the faces, stratified by cumulative area so that each face
// gets its share; per-face RNG streams keep the set independent of the thread count.
Samples sample_surface(const TriMesh& m, const std::vector<int>& faces, long n_area, std::uint64_t seed) {
  Samples s;
  std::vector<char> vused(m.n_vertices(), 0);
  for (int f : faces)
    for (int k = 0; k < 3; ++k) vused[m.F(f, k)] = 1;
  for (int v = 0; v < m.n_vertices(); ++v)
    if (vused[v]) s.points.push_back(m.V.row(v));
  double total_edge = 0, total_area = 0;
  for (int f : faces)
    for (int k = 0; k < 3; ++k) total_edge += (m.V.row(m.F(f, k)) - m.V.row(m.F(f, (k + 1) % 3))).norm() / 2;
  std::vector<double> area(faces.size());
  for (size_t i = 0; i < faces.size(); ++i) {
    const int f = faces[i];
    area[i] = 0.5 * (Eigen::Vector3d(m.V.row(m.F(f, 1)) - m.V.row(m.F(f, 0))))
                        .cross(Eigen::Vector3d(m.V.row(m.F(f, 2)) - m.V.row(m.F(f, 0))))
                        .norm();
    total_area += area[i];
  }
  const double edge_step = total_edge > 0 ? total_edge / std::max(1L, n_area / 10) : 1;
  for (int f : faces)
    for (int k = 0; k < 3; ++k) {  // each interior edge is visited from both faces: half each
      const Eigen::Vector3d a = m.V.row(m.F(f, k)), b = m.V.row(m.F(f, (k + 1) % 3));
      const int cnt = static_cast<int>((a - b).norm() / 2 / edge_step);
      for (int i = 1; i <= cnt; ++i) s.points.push_back(a + (b - a) * (double(i) / (2 * cnt + 1)));
    }
  s.first_area = s.points.size();
  double cum = 0;
  long taken = 0;
  for (size_t i = 0; i < faces.size(); ++i) {
    cum += area[i];
    const long upto = total_area > 0 ? std::lround(cum / total_area * n_area) : 0;
    const long cnt = upto - taken;
    taken = upto;
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(faces[i]));
    std::uniform_real_distribution<double> U(0.0, 1.0);
    const int f = faces[i];
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    for (long j = 0; j < cnt; ++j) {
      double r1 = U(rng), r2 = U(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      s.points.push_back(a + r1 * (b - a) + r2 * (c - a));
    }
  }
  return s;
}

OneSidedDistance measure(const Samples& s, const TriMesh& to) {
  std::vector<Triangle> tris;
  tris.reserve(to.n_faces());
  for (int f = 0; f < to.n_faces(); ++f) {
    const auto p = [&](int k) { return K::Point_3(to.V(to.F(f, k), 0), to.V(to.F(f, k), 1), to.V(to.F(f, k), 2)); };
    Triangle t(p(0), p(1), p(2));
    if (!t.is_degenerate()) tris.push_back(t);
  }
  if (tris.empty()) throw InvalidInput("hausdorff: target mesh has no non-degenerate triangle");
  Tree tree(tris.begin(), tris.end());
  tree.accelerate_distance_queries();
  std::vector<double> d(s.points.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, s.points.size(), 1024), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const Eigen::Vector3d& q = s.points[i];
      d[i] = std::sqrt(tree.squared_distance(K::Point_3(q.x(), q.y(), q.z())));
    }
  });
  OneSidedDistance o;
  o.samples = static_cast<long>(d.size());
  double sum = 0, sum2 = 0;  // serial sums: deterministic
  for (size_t i = 0; i < d.size(); ++i) {
    o.max = std::max(o.max, d[i]);
    if (i >= s.first_area) sum += d[i], sum2 += d[i] * d[i];
  }
  const double na = static_cast<double>(d.size() - s.first_area);
  o.mean = na > 0 ? sum / na : 0;
  o.rms = na > 0 ? std::sqrt(sum2 / na) : 0;
  return o;
}

}  // namespace

HausdorffResult hausdorff(const TriMesh& A, const TriMesh& B, const HausdorffOptions& o) {
  require(A.n_faces() > 0 && B.n_faces() > 0, "hausdorff", "both meshes need faces");
  require(o.samples >= 0, "hausdorff", "samples must be >= 0");
  const long n = o.samples > 0 ? o.samples : 10L * std::max(A.n_faces(), B.n_faces());
  HausdorffResult r;
  r.diag = bbox_diagonal(A);
  std::vector<int> fa = o.faces_a, fb(B.n_faces());
  for (int f : fa)
    if (f < 0 || f >= A.n_faces())
      throw InvalidInput("hausdorff: face id " + std::to_string(f) + " out of range [0, " + std::to_string(A.n_faces()) + ")");
  const bool restricted = !fa.empty();
  if (!restricted) {
    fa.resize(A.n_faces());
    for (int f = 0; f < A.n_faces(); ++f) fa[f] = f;
  }
  for (int f = 0; f < B.n_faces(); ++f) fb[f] = f;
  r.a_to_b = measure(sample_surface(A, fa, n, o.seed), B);
  if (!restricted) r.b_to_a = measure(sample_surface(B, fb, n, o.seed + 1), A);
  r.max = std::max(r.a_to_b.max, r.b_to_a.max);
  r.mean = std::max(r.a_to_b.mean, r.b_to_a.mean);
  r.rms = std::max(r.a_to_b.rms, r.b_to_a.rms);
  return r;
}

}  // namespace uvbrush
