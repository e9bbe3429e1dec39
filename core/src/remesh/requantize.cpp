#include "uvbrush/remesh/requantize.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "remesh/square_chart.h"
#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/param/stretch.h"

namespace uvbrush {

const char* to_string(GridFit f) {
  switch (f) {
    case GridFit::Exact: return "exact";
    case GridFit::Requantize: return "requantize";
    case GridFit::TooCoarse: return "too coarse";
  }
  return "?";
}

namespace {

using detail::SquareChart;

// Grid tolerance on perimeter positions in sample units (the sampler's, ALGORITHMS.md 11.1).
constexpr double kOnGrid = 1e-6;

struct Path {
  int start = 0, edges = 0;  // first loop position, number of loop edges
  int side = 0;              // 0..3, the side of the square it runs along
  int mate = -1;             // mate path, -1 if unmated
  int cls = -1;              // length class (a mate pair or an unmated path)
};

// Paths between consecutive nodes, in loop order from the node at perimeter coordinate 0.
std::vector<Path> paths_of(const SquareChart& c) {
  const int m = c.m();
  std::vector<int> nodes;
  for (int p = 0; p < m; ++p)
    if (c.is_node[p]) nodes.push_back(p);
  require(nodes.size() >= 4, "requantize", "the square chart has fewer than 4 cut-nodes (its corners)");
  for (int corner = 0; corner < 4; ++corner) {
    bool found = false;
    for (int p : nodes) {
      const double t = std::fmod(c.T[p], 4.0);
      found = found || std::abs(t - corner) < 1e-9 || (corner == 0 && std::abs(t - 4) < 1e-9);
    }
    require(found, "requantize", "no boundary wedge sits on corner " + std::to_string(corner) + " of the square");
  }
  std::vector<Path> paths(nodes.size());
  std::vector<int> path_of_edge(m, -1);
  for (size_t k = 0; k < nodes.size(); ++k) {
    Path& P = paths[k];
    P.start = nodes[k];
    const int end = k + 1 < nodes.size() ? nodes[k + 1] : nodes[0] + m;
    P.edges = end - P.start;
    const double mid = 0.5 * (c.T[P.start] + (end >= m ? c.T[end - m] + 4 : c.T[end]));
    P.side = static_cast<int>(std::floor(std::fmod(mid, 4.0)));
    for (int e = 0; e < P.edges; ++e) path_of_edge[(P.start + e) % m] = static_cast<int>(k);
  }
  int n_cls = 0;
  for (size_t k = 0; k < paths.size(); ++k) {
    Path& P = paths[k];
    const int q = c.mate[P.start];
    if (q >= 0) {
      P.mate = path_of_edge[q];
      require(P.mate != static_cast<int>(k), "requantize", "a cut-path is its own mate (the chart is not from a uvbrush square map)");
      const Path& Q = paths[P.mate];
      // The mate path runs the same 3D edges backwards: its last edge mates our first.
      require(Q.edges == P.edges && (Q.start + Q.edges - 1) % m == q, "requantize",
              "a cut-path and its mate differ (the chart is not from a uvbrush square map)");
      for (int e = 0; e < P.edges; ++e)
        require(c.mate[(P.start + e) % m] == (Q.start + Q.edges - 1 - e) % m, "requantize",
                "a cut-path and its mate differ (the chart is not from a uvbrush square map)");
    } else {
      for (int e = 0; e < P.edges; ++e)
        require(c.mate[(P.start + e) % m] < 0, "requantize", "a cut-path is only partly mated");
    }
    if (P.mate < 0 || P.mate > static_cast<int>(k)) P.cls = n_cls++;
    else P.cls = paths[P.mate].cls;
  }
  return paths;
}

int busiest_side(const std::vector<Path>& paths) {
  std::array<int, 4> count{};
  for (const Path& P : paths) ++count[P.side];
  return *std::max_element(count.begin(), count.end());
}

bool on_grid(const SquareChart& c, int G, double tolerance = kOnGrid) {
  for (int p = 0; p < c.m(); ++p)
    if (c.is_node[p] && std::abs(c.T[p] * G - std::round(c.T[p] * G)) > tolerance) return false;
  return true;
}

// Integer lengths per class: rounded targets, then the cheapest +-1 steps (single classes or
// alternating chains of up to three) until every side sums to exactly G. Empty when impossible.
std::vector<int> integer_lengths(const std::vector<Path>& paths, const std::vector<double>& target, int G) {
  const int n_cls = static_cast<int>(target.size());
  std::vector<std::array<int, 4>> touch(n_cls, std::array<int, 4>{});
  for (const Path& P : paths) ++touch[P.cls][P.side];
  std::vector<int> x(n_cls);
  for (int k = 0; k < n_cls; ++k) x[k] = std::max(1, static_cast<int>(std::lround(target[k])));
  auto deficits = [&] {
    std::array<long, 4> d{G, G, G, G};
    for (int k = 0; k < n_cls; ++k)
      for (int s = 0; s < 4; ++s) d[s] -= static_cast<long>(touch[k][s]) * x[k];
    return d;
  };
  auto imbalance = [](const std::array<long, 4>& d) { return std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2]) + std::abs(d[3]); };
  auto step_cost = [&](int k, int sign) {
    const double before = std::abs(x[k] - target[k]), after = std::abs(x[k] + sign - target[k]);
    return after - before;
  };
  // The cheapest class of each touch pattern and sign: a chain only needs one per pattern.
  for (int guard = 0; guard < 16 * n_cls + 64; ++guard) {
    const std::array<long, 4> d = deficits();
    const long D = imbalance(d);
    if (D == 0) return x;
    std::vector<std::pair<int, int>> steps;  // (class, sign), cheapest per (pattern, sign)
    {
      std::vector<std::pair<std::array<int, 4>, int>> seen;
      std::vector<double> best_cost;
      for (int sign : {+1, -1})
        for (int k = 0; k < n_cls; ++k) {
          if (sign < 0 && x[k] <= 1) continue;
          const double cost = step_cost(k, sign);
          size_t i = 0;
          while (i < seen.size() && !(seen[i].first == touch[k] && seen[i].second == sign)) ++i;
          if (i == seen.size()) seen.push_back({touch[k], sign}), best_cost.push_back(cost), steps.push_back({k, sign});
          else if (cost < best_cost[i]) best_cost[i] = cost, steps[i] = {k, sign};
        }
    }
    long best_gain = 0;
    double best_cost = std::numeric_limits<double>::infinity();
    std::vector<std::pair<int, int>> best_move;
    std::vector<std::pair<int, int>> move;
    auto evaluate = [&] {
      std::array<long, 4> e = d;
      double cost = 0;
      for (auto [k, sign] : move) {
        for (int s = 0; s < 4; ++s) e[s] -= static_cast<long>(touch[k][s]) * sign;
        cost += step_cost(k, sign);
      }
      for (size_t i = 0; i < move.size(); ++i)
        for (size_t j = i + 1; j < move.size(); ++j)
          if (move[i].first == move[j].first) return;  // one class at most once per move
      const long gain = D - imbalance(e);
      if (gain <= 0) return;
      const double per_unit = cost / static_cast<double>(gain);
      if (gain > best_gain || (gain == best_gain && per_unit < best_cost - 1e-12))
        best_gain = gain, best_cost = per_unit, best_move = move;
    };
    const size_t S = steps.size();
    for (size_t a = 0; a < S; ++a) {
      move = {steps[a]};
      evaluate();
      for (size_t b = 0; b < S; ++b) {
        move = {steps[a], steps[b]};
        evaluate();
        for (size_t c = 0; c < S; ++c) {
          move = {steps[a], steps[b], steps[c]};
          evaluate();
        }
      }
    }
    if (best_move.empty()) return {};
    for (auto [k, sign] : best_move) x[k] += sign;
  }
  return {};
}

}  // namespace

GridFit GridSupport::fit(int n) const {
  require(n >= kMinGrid && n <= kMaxGrid, "grid size",
          "n must be in [" + std::to_string(kMinGrid) + ", " + std::to_string(kMaxGrid) + "], got " + std::to_string(n));
  if (quantum > 0 && (n - 1) % quantum == 0) return GridFit::Exact;
  return n >= min_grid ? GridFit::Requantize : GridFit::TooCoarse;
}

std::vector<int> GridSupport::suggested(int up_to) const {
  std::vector<int> out(kThesisGrids.begin(), kThesisGrids.end());
  for (int n = 3; n <= up_to; n = 2 * n - 1) out.push_back(n);
  if (quantum > 0)
    for (long n = quantum + 1; n <= up_to; n += quantum) {
      if ((n - 1) / quantum > 64) break;
      out.push_back(static_cast<int>(n));
    }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  std::erase_if(out, [&](int n) { return n < min_grid || n > std::min(up_to, max_grid); });
  return out;
}

GridSupport grid_support(const TriMesh& mesh, const UvMap& uv) {
  const SquareChart c = detail::read_square_chart(mesh, uv, "grid support");
  GridSupport g;
  g.min_grid = std::max(kMinGrid, busiest_side(paths_of(c)) + 1);
  // A tolerance 1000x below the sampler's, so that every multiple of the quantum up to 1000 of it
  // is on the grid for the sampler too (node positions of uvbrush maps are exact to ~1e-13).
  for (int G = 1; G < kMaxGrid; ++G)
    if (on_grid(c, G, kOnGrid * 1e-3)) {
      g.quantum = G;
      break;
    }
  return g;
}

RequantizeResult requantize_square_map(const TriMesh& mesh, const UvMap& uv, int n, LuBackend backend) {
  require(n >= kMinGrid && n <= kMaxGrid, "requantize",
          "grid size n must be in [" + std::to_string(kMinGrid) + ", " + std::to_string(kMaxGrid) + "], got " + std::to_string(n));
  const SquareChart c = detail::read_square_chart(mesh, uv, "requantize");
  const int G = n - 1, m = c.m();
  RequantizeResult r;
  r.uv = uv;
  r.grid_intervals = G;
  if (on_grid(c, G)) return r;  // ALGORITHMS.md 7.3: adjust only when a node is off the grid

  const std::vector<Path> paths = paths_of(c);
  if (busiest_side(paths) > G)
    throw InvalidInput("requantize: grid " + std::to_string(n) + " is too coarse for this cut (a side of the square has " +
                       std::to_string(busiest_side(paths)) + " cut-paths, so n - 1 must be at least that)",
                       Hint::LargerRemeshGrid);
  auto path_end = [&](const Path& P) { return P.start + P.edges >= m ? c.T[P.start + P.edges - m] + 4 : c.T[P.start + P.edges]; };
  int n_cls = 0;
  for (const Path& P : paths) n_cls = std::max(n_cls, P.cls + 1);
  std::vector<double> target(n_cls, 0), uses(n_cls, 0);
  for (const Path& P : paths) target[P.cls] += G * (path_end(P) - c.T[P.start]), uses[P.cls] += 1;
  for (int k = 0; k < n_cls; ++k) target[k] /= uses[k];
  const std::vector<int> x = integer_lengths(paths, target, G);
  if (x.empty())
    throw InvalidInput("requantize: grid " + std::to_string(n) +
                       " is too coarse for this cut (no integer path lengths give every side exactly n - 1 intervals)",
                       Hint::LargerRemeshGrid);

  // New perimeter coordinate of every loop position. Paths in loop order starting at the corner
  // (0, 0); a mate path takes the mirror of the earlier path's relative positions exactly.
  size_t first = 0;
  for (size_t k = 0; k < paths.size(); ++k)
    if (std::abs(std::fmod(c.T[paths[k].start], 4.0)) < 1e-12 || std::abs(std::fmod(c.T[paths[k].start], 4.0) - 4) < 1e-12) first = k;
  std::vector<double> start_new(paths.size());
  double pos = 0;
  for (size_t i = 0; i < paths.size(); ++i) {
    const size_t k = (first + i) % paths.size();
    start_new[k] = pos;
    pos += static_cast<double>(x[paths[k].cls]) / G;
  }
  require(std::abs(pos - 4) < 1e-9, "requantize", "internal: path lengths do not add up to the perimeter");
  std::vector<std::vector<double>> rel(paths.size());
  for (size_t k = 0; k < paths.size(); ++k) {
    const Path& P = paths[k];
    rel[k].resize(P.edges + 1);
    const double t0 = c.T[P.start], len = path_end(P) - t0;
    for (int e = 0; e <= P.edges; ++e) {
      const int p = P.start + e;
      const double t = p >= m ? c.T[p - m] + 4 : c.T[p];
      rel[k][e] = e == 0 ? 0 : e == P.edges ? 1 : (t - t0) / len;
    }
  }
  for (size_t k = 0; k < paths.size(); ++k)
    if (paths[k].mate >= 0 && paths[k].mate < static_cast<int>(k))
      for (int e = 0; e <= paths[k].edges; ++e) rel[k][e] = 1 - rel[paths[k].mate][paths[k].edges - e];
  Eigen::MatrixX2d boundary(m, 2);
  for (size_t k = 0; k < paths.size(); ++k) {
    const Path& P = paths[k];
    const double g = static_cast<double>(x[P.cls]) / G;
    for (int e = 0; e < P.edges; ++e) {
      const int p = (P.start + e) % m;
      // Nodes land exactly on grid points: integer numerator over G.
      const double t = e == 0 ? start_new[k] : start_new[k] + g * rel[k][e];
      boundary.row(p) = detail::perimeter_point(t).transpose();
      if (e == 0 && std::abs(c.T[p] * G - std::round(c.T[p] * G)) > kOnGrid) ++r.moved_nodes;
    }
  }

  // Interior: 2D mean value weights of the current UV triangulation (Floater 2003), new boundary.
  TriMesh flat;
  flat.V = Eigen::MatrixX3d::Zero(c.n_wedges, 3);
  flat.V.leftCols<2>() = uv.uv;
  flat.F = uv.F_uv;
  require(count_invalid_faces(flat, uv.uv) == 0, "requantize", "the UV map has flipped or degenerate triangles");
  const Connectivity conn(flat.F, c.n_wedges);
  ConvexMapSolver solver(flat, conn, c.loop, backend);
  Eigen::MatrixX2d moved = solver.solve(convex_weights(flat, conn, WeightKind::MeanValue), boundary);
  for (int w = 0; w < c.n_wedges; ++w)
    if (c.vertex_of[w] < 0) moved.row(w) = uv.uv.row(w);  // unreferenced wedges stay
  for (int p = 0; p < m; ++p) moved.row(c.loop[p]) = boundary.row(p);
  if (!moved.allFinite())
    throw SolverFailure("requantize: the re-embedding for grid " + std::to_string(n) + " is not finite (degenerate UV triangles)");
  const int flipped = count_invalid_faces(flat, moved);
  if (flipped > 0)
    throw SolverFailure("requantize: re-embedding for grid " + std::to_string(n) + " flipped " + std::to_string(flipped) +
                        " triangle(s)");
  r.uv.uv = moved;
  r.changed = true;
  r.max_uv_displacement = (moved - uv.uv).rowwise().norm().maxCoeff();
  return r;
}

}  // namespace uvbrush
