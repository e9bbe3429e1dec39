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

bool has_bad_chord(const std::vector<std::pair<int, int>>& ch, const std::array<int, 4>& c) {
  for (auto [a, b] : ch)
    if (sides_of(a, c) & sides_of(b, c)) return true;
  return false;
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
  for (auto [p, q] : chords(conn, loop))
    if (sides_of(p, corners) & sides_of(q, corners)) b.bad_chords.emplace_back(loop[p], loop[q]);
  b.chords_on_a_side = static_cast<int>(b.bad_chords.size());
  return b;
}

BoundaryUv square_boundary(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                           int candidate, const std::function<void(double)>& progress) {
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
    if (has_bad_chord(ch, p.corners)) continue;
    if (seen++ == candidate) return square_boundary_with_corners(disk, conn, loop, p.corners);
  }
  require(fallback != nullptr, "square_boundary", "no corner placement found");
  // No equal-arc placement is chord-free (typical of sliced closed meshes, whose loops carry
  // faces with two cut edges): a local search around the best placements moves one corner at a
  // time by up to +-r loop positions while the number of chords on a side falls, then while the
  // displacement does. Its cost is O(tries * rounds * 4 * (2r + 1) * chords), linear in the loop
  // (the exhaustive (2r + 1)^4 neighbourhood it replaces took 50 s on a 1000-gon).
  if (!ch.empty()) {
    const int r = std::min(12, m / 8);
    const size_t tries = std::min<size_t>(unique.size(), 8);
    constexpr int kRounds = 8;
    double best_cost = std::numeric_limits<double>::infinity();
    std::array<int, 4> best{};
    for (size_t u = 0; u < tries; ++u) {
      if (progress) progress(double(u) / double(tries));
      const std::array<int, 4> base = unique[u].corners;
      std::array<int, 4> d{0, 0, 0, 0};
      auto placement = [&](const std::array<int, 4>& dd, std::array<int, 4>& c) {
        for (int k = 0; k < 4; ++k) c[k] = (base[k] + dd[k] + m) % m;
        std::sort(c.begin(), c.end());
        return c[0] != c[1] && c[1] != c[2] && c[2] != c[3];
      };
      auto displacement = [&](const std::array<int, 4>& dd) {
        return unique[u].cost + double(std::abs(dd[0]) + std::abs(dd[1]) + std::abs(dd[2]) + std::abs(dd[3])) / m;
      };
      std::array<int, 4> c{};
      int bad = placement(d, c) ? count_bad_chords(ch, c) : std::numeric_limits<int>::max();
      for (int round = 0; round < kRounds && bad > 0; ++round) {
        bool moved = false;
        for (int k = 0; k < 4; ++k) {
          std::array<int, 4> best_d = d;
          int best_bad = bad;
          for (int step = -r; step <= r; ++step) {
            std::array<int, 4> dd = d;
            dd[k] = step;
            if (dd == d || !placement(dd, c)) continue;
            const int nb = count_bad_chords(ch, c);
            if (nb < best_bad || (nb == best_bad && displacement(dd) < displacement(best_d))) best_bad = nb, best_d = dd;
          }
          if (best_d != d) d = best_d, bad = best_bad, moved = true;
        }
        if (!moved) break;
      }
      if (bad == 0 && displacement(d) < best_cost && placement(d, c)) best_cost = displacement(d), best = c;
      if (best_cost < std::numeric_limits<double>::infinity() && u >= 4) break;
    }
    if (best_cost < std::numeric_limits<double>::infinity()) return square_boundary_with_corners(disk, conn, loop, best);
  }
  // Far from the equal arcs (a fan-triangulated polygon needs corners next to its apex): a
  // chord is off every side iff each of its two open arcs holds a corner, so a chord-free
  // placement is a hitting set of those arcs. For sampled first corners, the greedy stabbing of
  // the arcs that miss it (sorted by their far end) gives the fewest further corners; when it
  // needs at most 3, the free ones go to the middles of the longest sides.
  if (!ch.empty()) {
    struct Arc {
      long lo, hi;  // loop positions, unwrapped: lo <= hi, lo >= 0
    };
    std::vector<Arc> arcs;
    arcs.reserve(2 * ch.size());
    for (auto [a0, b0] : ch) {
      const long a = std::min(a0, b0), b = std::max(a0, b0);
      if (b - a >= 2) arcs.push_back({a + 1, b - 1});
      if (a + m - b >= 2) arcs.push_back({b + 1, a + m - 1});
    }
    bool adjacent_chord = false;  // its arc between the two neighbours is empty: nothing hits it
    for (auto [a0, b0] : ch) adjacent_chord = adjacent_chord || std::abs(a0 - b0) == 1 || std::abs(a0 - b0) == m - 1;
    const int starts = adjacent_chord ? 0 : std::min(m, 256);
    double best_cost = std::numeric_limits<double>::infinity();
    std::array<int, 4> best{};
    std::vector<Arc> open;
    for (int t = 0; t < starts; ++t) {
      if (progress && t % 16 == 0) progress(double(t) / starts);
      const long p0 = static_cast<long>(t) * m / starts;
      open.clear();
      for (const Arc& arc : arcs) {
        // shift the arc to (p0, p0 + m) unless it holds p0
        long lo = arc.lo, hi = arc.hi;
        if (lo <= p0 && p0 <= hi) continue;
        if (lo - m <= p0 && p0 <= hi - m) continue;
        if (hi < p0) lo += m, hi += m;
        if (lo > p0 + m) lo -= m, hi -= m;
        if (lo <= p0) continue;
        open.push_back({lo, hi});
      }
      std::sort(open.begin(), open.end(), [](const Arc& x, const Arc& y) { return x.hi < y.hi; });
      std::vector<long> pts{p0};
      for (const Arc& arc : open)
        if (pts.back() < arc.lo) {
          pts.push_back(arc.hi);
          if (pts.size() > 4) break;
        }
      if (pts.size() > 4 || pts.back() >= p0 + m) continue;
      while (pts.size() < 4) {  // split the longest side at its middle
        size_t g = 0;
        double longest = -1;
        for (size_t k = 0; k < pts.size(); ++k) {
          const long e = k + 1 < pts.size() ? pts[k + 1] : p0 + m;
          if (e - pts[k] >= 2 && arc_at(e) - arc_at(pts[k]) > longest) longest = arc_at(e) - arc_at(pts[k]), g = k;
        }
        if (longest < 0) break;
        const long e = g + 1 < pts.size() ? pts[g + 1] : p0 + m;
        long mid = pts[g] + 1;
        while (mid + 1 < e && arc_at(mid + 1) - arc_at(pts[g]) <= longest / 2) ++mid;
        pts.insert(pts.begin() + static_cast<long>(g) + 1, mid);
      }
      if (pts.size() != 4) continue;
      double cost = 0;
      for (int k = 0; k < 4; ++k) cost += std::abs(arc_at(k < 3 ? pts[k + 1] : p0 + m) - arc_at(pts[k]) - L / 4) / L;
      std::array<int, 4> c{};
      for (int k = 0; k < 4; ++k) c[k] = static_cast<int>(pts[k] % m);
      std::sort(c.begin(), c.end());
      if (cost < best_cost && !has_bad_chord(ch, c)) best_cost = cost, best = c;
    }
    if (best_cost < std::numeric_limits<double>::infinity()) return square_boundary_with_corners(disk, conn, loop, best);
  }
  // Every placement leaves a chord on a side: return the best one and report the chords.
  return square_boundary_with_corners(disk, conn, loop, fallback->corners);
}

}  // namespace uvbrush
