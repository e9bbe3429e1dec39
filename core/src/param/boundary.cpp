#include "uvbrush/param/boundary.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <string>
#include <utility>

#include "uvbrush/errors.h"

namespace uvbrush {
namespace {

std::vector<double> cumulative_length(const TriMesh& disk, const std::vector<int>& loop) {
  const size_t m = loop.size();
  std::vector<double> s(m + 1, 0.0);
  for (size_t i = 0; i < m; ++i)
    s[i + 1] = s[i] + (disk.V.row(loop[i]) - disk.V.row(loop[(i + 1) % m])).norm();
  return s;
}

// Interior edges whose two ends are both on the loop, as pairs of loop positions.
std::vector<std::pair<int, int>> chords(const Connectivity& conn, const std::vector<int>& loop) {
  std::vector<int> pos(conn.n_vertices(), -1);
  for (size_t i = 0; i < loop.size(); ++i) pos[loop[i]] = static_cast<int>(i);
  std::vector<std::pair<int, int>> out;
  for (int e = 0; e < conn.n_edges(); ++e) {
    const int h = conn.edge_halfedge(e);
    if (conn.is_boundary_edge(e)) continue;
    const int a = pos[conn.from(h)], b = pos[conn.to(h)];
    if (a >= 0 && b >= 0) out.emplace_back(a, b);
  }
  return out;
}

// Side bitmask of loop position p for corners c0 < c1 < c2 < c3 (side k runs c_k .. c_{k+1}).
unsigned sides_of(int p, const std::array<int, 4>& c) {
  unsigned mask = 0;
  for (int k = 0; k < 4; ++k) {
    const int a = c[k], b = c[(k + 1) % 4];
    const bool inside = k < 3 ? (p >= a && p <= b) : (p >= a || p <= b);
    if (inside) mask |= 1u << k;
  }
  return mask;
}

int count_bad_chords(const std::vector<std::pair<int, int>>& ch, const std::array<int, 4>& c) {
  int bad = 0;
  for (auto [a, b] : ch)
    if (sides_of(a, c) & sides_of(b, c)) ++bad;
  return bad;
}

}  // namespace

BoundaryUv circle_boundary(const TriMesh& disk, const std::vector<int>& loop) {
  require(loop.size() >= 3, "circle_boundary", "loop has fewer than 3 vertices");
  const auto s = cumulative_length(disk, loop);
  BoundaryUv b;
  b.uv.resize(static_cast<Eigen::Index>(loop.size()), 2);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double t = 2 * std::numbers::pi * s[i] / s.back();
    b.uv.row(static_cast<Eigen::Index>(i)) << 0.5 + 0.5 * std::cos(t), 0.5 + 0.5 * std::sin(t);
  }
  return b;
}

BoundaryUv square_boundary_with_corners(const TriMesh& disk, const Connectivity& conn,
                                        const std::vector<int>& loop, const std::array<int, 4>& corners) {
  const int m = static_cast<int>(loop.size());
  for (int k = 0; k < 4; ++k)
    require(corners[k] >= 0 && corners[k] < m && (k == 0 || corners[k] > corners[k - 1]),
            "square_boundary", "corners must be increasing loop positions");
  const auto s = cumulative_length(disk, loop);
  BoundaryUv b;
  b.corners = corners;
  b.uv.resize(m, 2);
  const double L = s[m];
  auto arc = [&](int p) { return p <= m ? s[p] : L + s[p - m]; };  // arc length, unwrapped
  for (int k = 0; k < 4; ++k) {
    const int a = corners[k], e = k < 3 ? corners[k + 1] : corners[0] + m;
    const double len = arc(e) - arc(a);
    for (int p = a; p < e; ++p) {
      const double t = (arc(p) - arc(a)) / len;
      const int q = p % m;
      switch (k) {
        case 0: b.uv.row(q) << t, 0; break;
        case 1: b.uv.row(q) << 1, t; break;
        case 2: b.uv.row(q) << 1 - t, 1; break;
        default: b.uv.row(q) << 0, 1 - t; break;
      }
    }
  }
  b.chords_on_a_side = count_bad_chords(chords(conn, loop), corners);
  return b;
}

BoundaryUv square_boundary(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                           int candidate) {
  const int m = static_cast<int>(loop.size());
  if (m < 4) throw InvalidInput("square_boundary: the boundary has " + std::to_string(m) + " vertices; the square needs at least 4", Hint::CircleDomain);
  const auto s = cumulative_length(disk, loop);
  const double L = s.back();
  auto arc_at = [&](long p) { return s[p % m] + static_cast<double>(p / m) * L; };
  // For each start vertex, the loop vertices nearest to the quarter points.
  struct Placement {
    double cost;
    std::array<int, 4> corners;
  };
  std::vector<Placement> placements;
  placements.reserve(m);
  for (int i = 0; i < m; ++i) {
    std::array<long, 4> c{i, 0, 0, 0};
    double cost = 0;
    bool ok = true;
    for (int k = 1; k < 4; ++k) {
      const double target = s[i] + k * L / 4;
      long lo = c[k - 1] + 1, hi = i + m - (4 - k);  // keep corners distinct and ordered
      if (lo > hi) { ok = false; break; }
      // binary search for the first position with arc >= target
      long a = lo, bnd = hi;
      while (a < bnd) {
        const long mid = (a + bnd) / 2;
        if (arc_at(mid) < target) a = mid + 1; else bnd = mid;
      }
      long best = a;
      if (a > lo && std::abs(arc_at(a - 1) - target) <= std::abs(arc_at(a) - target)) best = a - 1;
      c[k] = best;
      cost += std::abs(arc_at(best) - target);
    }
    if (!ok) continue;
    std::array<int, 4> sorted{};
    for (int k = 0; k < 4; ++k) sorted[k] = static_cast<int>(c[k] % m);
    std::sort(sorted.begin(), sorted.end());
    placements.push_back({cost / L, sorted});
  }
  // Corner quality: a UV corner has angle pi/2, so prefer loop vertices whose 3D boundary angle
  // (sum of their corner angles) is near pi/2. Without this term every phase of a planar square
  // sheet whose corners hit vertices at the quarter points ties, mid-side vertices included.
  std::vector<double> beta(disk.n_vertices(), 0.0);
  for (int f = 0; f < disk.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = disk.V.row(disk.F(f, k));
      const Eigen::Vector3d e1 = Eigen::Vector3d(disk.V.row(disk.F(f, (k + 1) % 3))) - p;
      const Eigen::Vector3d e2 = Eigen::Vector3d(disk.V.row(disk.F(f, (k + 2) % 3))) - p;
      beta[disk.F(f, k)] += std::atan2(e1.cross(e2).norm(), e1.dot(e2));
    }
  for (Placement& p : placements)
    for (int c : p.corners) p.cost += 0.05 * std::abs(beta[loop[c]] - std::numbers::pi / 2) / std::numbers::pi;
  std::stable_sort(placements.begin(), placements.end(),
                   [](const Placement& x, const Placement& y) { return x.cost < y.cost; });
  // Drop repeats (the same corner set is found from each of its four corners), keeping the
  // cheapest copy and the cost order.
  std::vector<Placement> unique;
  {
    std::vector<size_t> idx(placements.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return placements[a].corners < placements[b].corners; });
    std::vector<char> keep(placements.size(), 0);
    for (size_t i = 0; i < idx.size(); ++i)
      keep[idx[i]] = i == 0 || placements[idx[i]].corners != placements[idx[i - 1]].corners;
    for (size_t i = 0; i < placements.size(); ++i)
      if (keep[i]) unique.push_back(placements[i]);
  }
  const auto ch = chords(conn, loop);
  int seen = 0;
  const Placement* fallback = unique.empty() ? nullptr : &unique.front();
  for (const Placement& p : unique) {
    if (count_bad_chords(ch, p.corners) > 0) continue;
    if (seen++ == candidate) return square_boundary_with_corners(disk, conn, loop, p.corners);
  }
  require(fallback != nullptr, "square_boundary", "no corner placement found");
  // No equal-arc placement is chord-free (typical of sliced closed meshes, whose loops carry
  // faces with two cut edges): search the neighbourhood of the best placements, moving each
  // corner by up to +-r loop positions, for the cheapest chord-free one.
  if (!ch.empty()) {
    const int r = std::min(12, m / 8);
    const size_t tries = std::min<size_t>(unique.size(), 64);
    double best_cost = std::numeric_limits<double>::infinity();
    std::array<int, 4> best{};
    for (size_t u = 0; u < tries; ++u) {
      const std::array<int, 4> base = unique[u].corners;
      for (int d0 = -r; d0 <= r; ++d0)
        for (int d1 = -r; d1 <= r; ++d1)
          for (int d2 = -r; d2 <= r; ++d2)
            for (int d3 = -r; d3 <= r; ++d3) {
              std::array<int, 4> c{(base[0] + d0 + m) % m, (base[1] + d1 + m) % m, (base[2] + d2 + m) % m,
                                   (base[3] + d3 + m) % m};
              std::sort(c.begin(), c.end());
              if (c[0] == c[1] || c[1] == c[2] || c[2] == c[3]) continue;
              const double cost = unique[u].cost + (std::abs(d0) + std::abs(d1) + std::abs(d2) + std::abs(d3)) * L / m / L;
              if (cost >= best_cost || count_bad_chords(ch, c) > 0) continue;
              best_cost = cost;
              best = c;
            }
      if (best_cost < std::numeric_limits<double>::infinity() && u >= 4) break;
    }
    if (best_cost < std::numeric_limits<double>::infinity()) return square_boundary_with_corners(disk, conn, loop, best);
  }
  // Every placement leaves a chord on a side: return the best one and report the chords.
  return square_boundary_with_corners(disk, conn, loop, fallback->corners);
}

}  // namespace uvbrush
