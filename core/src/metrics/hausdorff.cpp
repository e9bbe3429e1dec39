#include "uvbrush/metrics/hausdorff.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/geometry.h"
#include "uvbrush/metrics/triangle_bvh.h"

namespace uvbrush {
namespace {

struct Samples {
  std::vector<Eigen::Vector3d> points;  // vertices and edge samples first, then area samples
  std::vector<int> face;                // per point after the vertices: the face it lies on
  size_t first_area = 0;
  size_t first_face_sample = 0;         // the vertices come first
};

// A small counter-based RNG (SplitMix64): one stream per face, cheap to start, so the sample set
// does not depend on the thread count (a std::mt19937_64 per face cost more than the queries).
struct SplitMix {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
};

// Metro's sampling: every vertex, points along every edge (about a tenth of the budget, by
// length), and area-uniform points on the faces, stratified by cumulative area so that each face
// gets its share. Counts come from serial prefix sums; the points are written in parallel.
Samples sample_surface(const TriMesh& m, const std::vector<int>& faces, long n_area, std::uint64_t seed) {
  Samples s;
  std::vector<char> vused(m.n_vertices(), 0);
  for (int f : faces)
    for (int k = 0; k < 3; ++k) vused[m.F(f, k)] = 1;
  for (int v = 0; v < m.n_vertices(); ++v)
    if (vused[v]) s.points.push_back(m.V.row(v));
  const size_t nf = faces.size();
  std::vector<double> area(nf), half_edges(nf);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nf, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const int f = faces[i];
      const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      area[i] = 0.5 * (b - a).cross(c - a).norm();
      half_edges[i] = ((a - b).norm() + (b - c).norm() + (c - a).norm()) / 2;
    }
  });
  double total_edge = 0, total_area = 0;
  for (size_t i = 0; i < nf; ++i) total_edge += half_edges[i], total_area += area[i];
  const double edge_step = total_edge > 0 ? total_edge / std::max(1L, n_area / 10) : 1;
  // Per face: edge samples (each interior edge is visited from both faces: half each) and area samples.
  std::vector<size_t> edge_at(nf + 1, 0), area_at(nf + 1, 0);
  double cum = 0;
  long taken = 0;
  auto edge_count = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return static_cast<int>((a - b).norm() / 2 / edge_step); };
  for (size_t i = 0; i < nf; ++i) {
    const int f = faces[i];
    int ec = 0;
    for (int k = 0; k < 3; ++k) ec += edge_count(m.V.row(m.F(f, k)), m.V.row(m.F(f, (k + 1) % 3)));
    edge_at[i + 1] = edge_at[i] + static_cast<size_t>(ec);
    cum += area[i];
    const long upto = total_area > 0 ? std::lround(cum / total_area * n_area) : 0;
    area_at[i + 1] = area_at[i] + static_cast<size_t>(upto - taken);
    taken = upto;
  }
  const size_t base = s.points.size();
  s.first_face_sample = base;
  s.first_area = base + edge_at[nf];
  s.points.resize(s.first_area + area_at[nf]);
  s.face.resize(s.points.size() - base);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nf, 1024), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const int f = faces[i];
      size_t e = base + edge_at[i];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d a = m.V.row(m.F(f, k)), b = m.V.row(m.F(f, (k + 1) % 3));
        const int cnt = edge_count(a, b);
        for (int j = 1; j <= cnt; ++j) s.face[e - base] = f, s.points[e++] = a + (b - a) * (double(j) / (2 * cnt + 1));
      }
      SplitMix rng{seed * 0x9E3779B97F4A7C15ull ^ (static_cast<std::uint64_t>(f) * 0xD1B54A32D192ED03ull)};
      const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      for (size_t j = s.first_area + area_at[i]; j < s.first_area + area_at[i + 1]; ++j) {
        double r1 = rng.uniform(), r2 = rng.uniform();
        if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
        s.points[j] = a + r1 * (b - a) + r2 * (c - a);
        s.face[j - base] = f;
      }
    }
  });
  return s;
}

OneSidedDistance measure(const Samples& s, const TriMesh& source, const TriMesh& to, const HausdorffOptions& opt,
                         double from, double span) {
  const std::function<void(double)>& progress = opt.on_progress;
  const TriangleBvh bvh(to);
  std::vector<double> d(s.points.size());
  // Consecutive samples lie close together (same face, neighbouring faces): the previous closest
  // triangle is a good first bound and prunes most of the walk. The distance found does not
  // depend on the hint, so the figures do not depend on the thread count or the blocks. Blocks of
  // 2^20 samples in turn, with progress (and a chance to cancel) between them.
  constexpr size_t kBlock = size_t(1) << 20;
  for (size_t b0 = 0; b0 < s.points.size(); b0 += kBlock) {
  if (progress) progress(from + span * double(b0) / double(s.points.size()));
  tbb::parallel_for(tbb::blocked_range<size_t>(b0, std::min(s.points.size(), b0 + kBlock), 4096), [&](const tbb::blocked_range<size_t>& r) {
    int hint = -1;
    constexpr size_t kBatch = 32;
    for (size_t i = r.begin(); i < r.end(); i += kBatch) {
      const int n = static_cast<int>(std::min(kBatch, r.end() - i));
      bvh.squared_distances(&s.points[i], n, &d[i], hint);
      for (int k = 0; k < n; ++k) d[i + static_cast<size_t>(k)] = std::sqrt(d[i + static_cast<size_t>(k)]);
    }
  });
  }
  OneSidedDistance o;
  double sum = 0, sum2 = 0;  // serial sums: deterministic
  for (size_t i = 0; i < d.size(); ++i) {
    o.max = std::max(o.max, d[i]);
    if (i >= s.first_area) sum += d[i], sum2 += d[i] * d[i];
  }
  const double na = static_cast<double>(d.size() - s.first_area);
  o.mean = na > 0 ? sum / na : 0;
  o.rms = na > 0 ? std::sqrt(sum2 / na) : 0;
  o.samples = static_cast<long>(d.size());
  if (opt.refine_faces > 0 && !s.face.empty()) {
    // The max: the faces of the largest sampled distances, sampled again on a barycentric grid
    // of about refine_samples points each (HausdorffOptions::refine_faces).
    std::vector<std::pair<double, int>> worst;  // (distance, face), one per face
    {
      std::vector<double> face_max(static_cast<size_t>(source.n_faces()), -1);
      for (size_t i = s.first_face_sample; i < d.size(); ++i) {
        double& m = face_max[static_cast<size_t>(s.face[i - s.first_face_sample])];
        m = std::max(m, d[i]);
      }
      for (int f = 0; f < source.n_faces(); ++f)
        if (face_max[static_cast<size_t>(f)] >= 0) worst.emplace_back(face_max[static_cast<size_t>(f)], f);
      const size_t k = std::min(worst.size(), static_cast<size_t>(opt.refine_faces));
      std::partial_sort(worst.begin(), worst.begin() + static_cast<std::ptrdiff_t>(k), worst.end(), std::greater<>());
      worst.resize(k);
    }
    const int rows = std::max(1, static_cast<int>(std::sqrt(2.0 * opt.refine_samples)));  // rows (rows + 1) / 2 points
    std::vector<Eigen::Vector3d> pts;
    pts.reserve(worst.size() * static_cast<size_t>(rows) * (rows + 1) / 2);
    for (const auto& [dist, f] : worst) {
      const Eigen::Vector3d a = source.V.row(source.F(f, 0)), b = source.V.row(source.F(f, 1)), c = source.V.row(source.F(f, 2));
      for (int i = 0; i < rows; ++i)
        for (int j = 0; i + j < rows; ++j) {
          const double u = (i + 1.0 / 3) / rows, v = (j + 1.0 / 3) / rows;
          pts.push_back(a + u * (b - a) + v * (c - a));
        }
    }
    std::vector<double> dr(pts.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pts.size(), 1024), [&](const tbb::blocked_range<size_t>& r) {
      int hint = -1;
      constexpr size_t kBatch = 32;
      for (size_t i = r.begin(); i < r.end(); i += kBatch) {
        const int n = static_cast<int>(std::min(kBatch, r.end() - i));
        bvh.squared_distances(&pts[i], n, &dr[i], hint);
      }
    });
    for (double x : dr) o.max = std::max(o.max, std::sqrt(x));
    o.samples += static_cast<long>(pts.size());
  }
  return o;
}

}  // namespace

HausdorffResult hausdorff(const TriMesh& A, const TriMesh& B, const HausdorffOptions& o) {
  require(A.n_faces() > 0 && B.n_faces() > 0, "hausdorff", "both meshes need faces");
  check_options(o);
  for (const TriMesh* m : {&A, &B}) {
    const char* which = m == &A ? "first" : "second";
    if (!m->V.allFinite()) throw InvalidInput(std::string("hausdorff: the ") + which + " mesh has a NaN or Inf coordinate");
    if (m->F.minCoeff() < 0 || m->F.maxCoeff() >= m->n_vertices())
      throw InvalidInput(std::string("hausdorff: a face of the ") + which + " mesh names a vertex outside [0, " +
                         std::to_string(m->n_vertices()) + ")");
  }
  const long n = o.samples > 0 ? o.samples : std::min(o.max_samples, 10L * std::max(A.n_faces(), B.n_faces()));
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
  r.a_to_b = measure(sample_surface(A, fa, n, o.seed), A, B, o, 0, restricted ? 1 : 0.5);
  if (!restricted) r.b_to_a = measure(sample_surface(B, fb, n, o.seed + 1), B, A, o, 0.5, 0.5);
  r.max = std::max(r.a_to_b.max, r.b_to_a.max);
  r.mean = std::max(r.a_to_b.mean, r.b_to_a.mean);
  r.rms = std::max(r.a_to_b.rms, r.b_to_a.rms);
  return r;
}

}  // namespace uvbrush
