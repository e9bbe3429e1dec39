#include "uvbrush/param/gi_boundary.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "uvbrush/errors.h"

namespace uvbrush {
namespace {

struct Path {
  int start = 0;   // loop position of its first wedge (unwrapped: may exceed m for the last path)
  int edges = 0;   // loop edges in it
  long g = 0;      // integer length in grid intervals
  int mate = -1;   // index of the mate path, -1 if unmated (input boundary)
};

// Edge id of the uncut mesh between u and v.
int edge_between(const Connectivity& c, int u, int v) {
  for (int h : c.outgoing(u))
    if (c.to(h) == v) return c.edge(h);
  for (int h : c.outgoing(v))
    if (c.to(h) == u) return c.edge(h);
  return -1;
}

// UV of perimeter position t in [0, 4G] (ALGORITHMS.md 7.2).
Eigen::Vector2d perimeter_uv(double t, int G) {
  const double s = t / G;
  if (s <= 1) return {s, 0};
  if (s <= 2) return {1, s - 1};
  if (s <= 3) return {3 - s, 1};
  return {0, 4 - s};
}

}  // namespace

GiBoundary geometry_image_boundary(const TriMesh& mesh, const Connectivity& conn, const std::vector<char>& is_cut,
                                   const Disk& disk, const Connectivity& dconn, int G, int phase_rank) {
  require(G >= 1 && G <= (1 << 22), "geometry_image_boundary", "grid intervals must be in [1, 4194304]");
  const int m0 = static_cast<int>(disk.loop.size());
  require(m0 >= 3, "geometry_image_boundary", "loop too short");
  const long N = 4L * G;
  std::vector<int> cut_degree(mesh.n_vertices(), 0);
  for (int e = 0; e < conn.n_edges(); ++e)
    if (is_cut[e]) ++cut_degree[conn.from(conn.edge_halfedge(e))], ++cut_degree[conn.to(conn.edge_halfedge(e))];

  // Rotate the loop so that it starts at a node (or keep wedge order when there is none).
  int first_node = -1;
  for (int i = 0; i < m0 && first_node < 0; ++i)
    if (cut_degree[disk.wedge_vertex[disk.loop[i]]] != 2) first_node = i;
  std::vector<int> loop(m0);
  const int shift = std::max(first_node, 0);
  for (int i = 0; i < m0; ++i) loop[i] = disk.loop[(i + shift) % m0];
  const int m = m0;
  auto orig = [&](int p) { return disk.wedge_vertex[loop[((p % m) + m) % m]]; };

  // Loop edges -> uncut edges -> mates; unwrapped cumulative 3D arc length.
  std::vector<int> loop_edge(m), mate(m, -1);
  std::vector<std::vector<int>> uses(conn.n_edges());
  std::vector<double> arc(2 * m + 1, 0.0);
  for (int i = 0; i < m; ++i) {
    loop_edge[i] = edge_between(conn, orig(i), orig(i + 1));
    if (loop_edge[i] < 0) throw SolverFailure("geometry_image_boundary: loop edge not in the mesh");
    uses[loop_edge[i]].push_back(i);
  }
  for (int i = 0; i < 2 * m; ++i)
    arc[i + 1] = arc[i] + (mesh.V.row(orig(i)) - mesh.V.row(orig(i + 1))).norm();
  for (int i = 0; i < m; ++i) {
    const auto& u = uses[loop_edge[i]];
    if (u.size() == 2) mate[i] = u[0] == i ? u[1] : u[0];
  }
  auto is_node = [&](int p) { return cut_degree[orig(p)] != 2; };

  // Cut-paths between nodes.
  std::vector<Path> paths;
  std::vector<int> path_of_edge(m, -1);
  if (first_node < 0) {
    paths.push_back({0, m, N, -1});
  } else {
    for (int i = 0; i < m;) {
      int j = i + 1;
      while (j < m && !is_node(j)) ++j;
      paths.push_back({i, j - i, 0, -1});
      i = j;
    }
  }
  for (size_t k = 0; k < paths.size(); ++k)
    for (int e = paths[k].start; e < paths[k].start + paths[k].edges; ++e) path_of_edge[e % m] = static_cast<int>(k);
  for (Path& p : paths)
    if (mate[p.start % m] >= 0) p.mate = path_of_edge[mate[p.start % m]];
  if (static_cast<long>(paths.size()) > N)
    throw InvalidInput("geometry_image_boundary: grid too coarse for a cut with " + std::to_string(paths.size()) + " paths", Hint::LargerGrid);

  // Step A: integer lengths, mates equal, summing to N.
  const double L = arc[m];
  auto len = [&](const Path& p) { return arc[p.start + p.edges] - arc[p.start]; };
  if (first_node >= 0) {
    std::vector<double> tau(paths.size());
    for (size_t k = 0; k < paths.size(); ++k) {
      tau[k] = N * len(paths[k]) / L;
      paths[k].g = std::max(1L, std::lround(tau[k]));
    }
    for (size_t k = 0; k < paths.size(); ++k)
      if (paths[k].mate > static_cast<int>(k)) paths[paths[k].mate].g = paths[k].g;
    long sum = 0;
    for (const Path& p : paths) sum += p.g;
    while (sum != N) {
      const int dir = sum < N ? 1 : -1;
      double best = std::numeric_limits<double>::infinity();
      int pick = -1;
      for (size_t k = 0; k < paths.size(); ++k) {
        const Path& p = paths[k];
        if (p.mate >= 0 && p.mate < static_cast<int>(k)) continue;  // a pair is decided at its first path
        const long step = p.mate >= 0 ? 2 : 1;
        if (std::abs(sum + dir * step - N) >= std::abs(sum - N)) continue;  // would overshoot
        if (p.g + dir < 1) continue;
        double inc = std::abs(p.g + dir - tau[k]) - std::abs(p.g - tau[k]);
        if (p.mate >= 0) inc *= 2;
        inc /= step;  // per unit of correction
        if (inc < best) best = inc, pick = static_cast<int>(k);
      }
      if (pick < 0) throw InvalidInput("geometry_image_boundary: cannot make the path lengths sum to 4G");
      paths[pick].g += dir;
      sum += dir;
      if (paths[pick].mate >= 0) paths[paths[pick].mate].g += dir, sum += dir;
    }
  }

  // Boundary angle of each loop wedge (sum of its 3D corner angles).
  std::vector<double> beta(disk.mesh.n_vertices(), 0.0);
  for (int f = 0; f < disk.mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = disk.mesh.V.row(disk.mesh.F(f, k));
      const Eigen::Vector3d e1 = Eigen::Vector3d(disk.mesh.V.row(disk.mesh.F(f, (k + 1) % 3))) - p;
      const Eigen::Vector3d e2 = Eigen::Vector3d(disk.mesh.V.row(disk.mesh.F(f, (k + 2) % 3))) - p;
      beta[disk.mesh.F(f, k)] += std::atan2(e1.cross(e2).norm(), e1.dot(e2));
    }
  auto beta_at = [&](int p) { return beta[loop[((p % m) + m) % m]]; };

  // Interior edges with both ends on the loop, as loop positions.
  std::vector<int> pos_of_wedge(disk.mesh.n_vertices(), -1);
  for (int i = 0; i < m; ++i) pos_of_wedge[loop[i]] = i;
  std::vector<std::pair<int, int>> chords;
  for (int e = 0; e < dconn.n_edges(); ++e) {
    if (dconn.is_boundary_edge(e)) continue;
    const int h = dconn.edge_halfedge(e);
    const int a = pos_of_wedge[dconn.from(h)], b = pos_of_wedge[dconn.to(h)];
    if (a >= 0 && b >= 0) chords.emplace_back(a, b);
  }

  // Perimeter position of loop position p (0 <= p < m) for a path list with start positions.
  struct Layout {
    std::vector<Path> paths;
    std::vector<long> t0;  // perimeter start of each path (mod N)
  };
  auto position = [&](const Layout& lay, int p) {
    // paths are sorted by start; find the last with start <= p
    int lo = 0, hi = static_cast<int>(lay.paths.size()) - 1;
    while (lo < hi) {
      const int mid = (lo + hi + 1) / 2;
      if (lay.paths[mid].start <= p) lo = mid; else hi = mid - 1;
    }
    const Path& q = lay.paths[lo];
    const double frac = (arc[p] - arc[q.start]) / len(q);
    return std::fmod(static_cast<double>(lay.t0[lo]) + q.g * frac, static_cast<double>(N));
  };
  auto side_mask = [&](double t) {
    // corners belong to both sides; t in [0, N)
    unsigned mask = 0;
    for (int s = 0; s < 4; ++s) {
      const double a = s * G, b = (s + 1) * G;
      if ((t >= a && t <= b) || (s == 3 && t == 0)) mask |= 1u << s;
    }
    return mask;
  };
  const double mean_spacing = static_cast<double>(N) / m;

  // Step B: search the phase r; apply corner splits in order; keep the cheapest chord-free one.
  double best_cost = std::numeric_limits<double>::infinity();
  Layout best;
  int best_r = -1, min_bad = std::numeric_limits<int>::max();
  std::vector<std::tuple<double, long, Layout>> feasible_phases;  // for phase_rank > 0
  std::vector<std::pair<int, int>> fewest_bad;
  // Phases are tried on a 1024-step subset for fine grids (e.g. the lcm grid that serves several
  // remesh sizes at once); every phase for G <= 256.
  const long phase_step = std::max(1L, N / 1024);
  for (long r = 0; r < N; r += phase_step) {
    Layout lay;
    lay.paths = paths;
    double cost = 0;
    bool feasible = true;
    for (int c = 0; c < 4 && feasible; ++c) {
      // perimeter starts for the current path list
      lay.t0.assign(lay.paths.size(), 0);
      long acc = r;
      for (size_t k = 0; k < lay.paths.size(); ++k) lay.t0[k] = acc % N, acc += lay.paths[k].g;
      const long T = c * static_cast<long>(G);
      int host = -1;
      long offset = 0;
      for (size_t k = 0; k < lay.paths.size(); ++k) {
        const long d = ((T - lay.t0[k]) % N + N) % N;
        if (d < lay.paths[k].g) { host = static_cast<int>(k); offset = d; break; }
      }
      if (offset == 0) {  // a node sits on the corner
        cost += std::abs(beta_at(lay.paths[host].start) - std::numbers::pi / 2);
        continue;
      }
      Path P = lay.paths[host];
      if (P.edges < 2) { feasible = false; break; }
      // interior wedge whose tentative position is nearest to the corner
      const double target = static_cast<double>(offset) / P.g;
      int best_k = 1;
      double best_d = std::numeric_limits<double>::infinity();
      for (int k = 1; k < P.edges; ++k) {
        const double d = std::abs((arc[P.start + k] - arc[P.start]) / len(P) - target);
        if (d < best_d) best_d = d, best_k = k;
      }
      cost += std::abs(beta_at(P.start + best_k) - std::numbers::pi / 2) + 0.1 * best_d * P.g / mean_spacing;
      const long ga = offset, gb = P.g - offset;
      const int k_host = host;
      std::vector<Path> next;
      const int pm = P.mate;
      // the mate's split point: loop edge P.start + best_k has its mate at q; x' = wedge q + 1
      int split_mate_at = -1;
      if (pm >= 0) {
        const int q = mate[(P.start + best_k) % m];
        const Path& M = lay.paths[pm];
        // unwrapped position of wedge q + 1 inside M
        int pos = q + 1;
        while (pos <= M.start) pos += m;
        while (pos > M.start + M.edges) pos -= m;
        split_mate_at = pos - M.start;
        if (split_mate_at <= 0 || split_mate_at >= M.edges) { feasible = false; break; }
      }
      for (size_t k = 0; k < lay.paths.size(); ++k) {
        const Path& Q = lay.paths[k];
        if (static_cast<int>(k) == k_host) {
          next.push_back({Q.start, best_k, ga, -1});
          next.push_back({Q.start + best_k, Q.edges - best_k, gb, -1});
        } else if (static_cast<int>(k) == pm) {
          next.push_back({Q.start, split_mate_at, gb, -1});
          next.push_back({Q.start + split_mate_at, Q.edges - split_mate_at, ga, -1});
        } else {
          next.push_back(Q);
        }
      }
      // re-derive mates from the first edge of every path
      std::vector<int> first_edge_path(m, -1);
      for (size_t k = 0; k < next.size(); ++k) first_edge_path[next[k].start % m] = static_cast<int>(k);
      for (Path& Q : next) {
        Q.mate = -1;
        const int me = mate[Q.start % m];
        if (me < 0) continue;
        // the mate path ends with edge `me`; its first edge is the mate of our last edge
        const int last = (Q.start + Q.edges - 1) % m;
        Q.mate = first_edge_path[mate[last]];
      }
      lay.paths = std::move(next);
    }
    if (!feasible) continue;
    lay.t0.assign(lay.paths.size(), 0);
    long acc = r;
    for (size_t k = 0; k < lay.paths.size(); ++k) lay.t0[k] = acc % N, acc += lay.paths[k].g;
    std::vector<std::pair<int, int>> bad_here;
    for (auto [a, b] : chords)
      if (side_mask(position(lay, a)) & side_mask(position(lay, b))) bad_here.emplace_back(orig(a), orig(b));
    const int bad = static_cast<int>(bad_here.size());
    if (bad < min_bad) min_bad = bad, fewest_bad = std::move(bad_here);
    if (bad > 0) continue;
    if (phase_rank > 0) feasible_phases.emplace_back(cost, r, lay);
    if (cost < best_cost) best_cost = cost, best = lay, best_r = static_cast<int>(r);
  }
  GiBoundary out;
  if (phase_rank > 0 && best_r >= 0) {
    // The phase_rank-th of the cheapest chord-free phases at least N / 16 apart from each other.
    std::stable_sort(feasible_phases.begin(), feasible_phases.end(),
                     [](const auto& a, const auto& b) { return std::get<0>(a) < std::get<0>(b); });
    std::vector<long> chosen;
    const long spacing = std::max(1L, N / 16);
    for (const auto& [cost, r, lay] : feasible_phases) {
      bool apart = true;
      for (long c : chosen) apart = apart && std::min((r - c + N) % N, (c - r + N) % N) >= spacing;
      if (!apart) continue;
      chosen.push_back(r);
      if (static_cast<int>(chosen.size()) == phase_rank + 1) {
        best_cost = cost, best = lay, best_r = static_cast<int>(r);
        break;
      }
    }
    if (static_cast<int>(chosen.size()) < phase_rank + 1) {
      out.feasible = false;  // no such phase: bad_chords stays empty
      return out;
    }
  }
  if (best_r < 0) {
    if (min_bad == std::numeric_limits<int>::max())
      throw InvalidInput("square boundary: no corner placement puts the four corners on cut-nodes");
    out.feasible = false;
    out.bad_chords = std::move(fewest_bad);
    return out;
  }

  // Step C: placement, mates mirrored exactly.
  out.grid_intervals = G;
  out.paths = static_cast<int>(best.paths.size());
  out.rotation = best_r;
  out.corner_cost = best_cost;
  std::vector<double> t(m, 0.0);
  std::vector<char> placed(best.paths.size(), 0);
  for (size_t k = 0; k < best.paths.size(); ++k) {
    if (placed[k]) continue;
    const Path& Q = best.paths[k];
    std::vector<double> off(Q.edges + 1);
    for (int i = 0; i <= Q.edges; ++i) off[i] = i == Q.edges ? Q.g : Q.g * ((arc[Q.start + i] - arc[Q.start]) / len(Q));
    for (int i = 0; i < Q.edges; ++i) t[(Q.start + i) % m] = static_cast<double>(best.t0[k]) + off[i];
    placed[k] = 1;
    if (Q.mate >= 0 && !placed[Q.mate]) {
      const Path& M = best.paths[Q.mate];
      // wedge i of M is wedge (edges - i) of Q: offset g - off
      for (int i = 0; i < M.edges; ++i) t[(M.start + i) % m] = static_cast<double>(best.t0[Q.mate]) + (Q.g - off[Q.edges - i]);
      placed[Q.mate] = 1;
    }
  }
  out.boundary.uv.resize(m0, 2);
  out.mate_of_position.assign(m0, -1);
  for (int i = 0; i < m; ++i) {
    const int orig_pos = (i + shift) % m0;  // back to the disk's loop order
    out.boundary.uv.row(orig_pos) = perimeter_uv(std::fmod(t[i], static_cast<double>(N)), G);
    if (mate[i] >= 0) out.mate_of_position[orig_pos] = (mate[i] + shift) % m0;
  }
  // Every grid multiple of G on the perimeter is a corner, and Step B put a node on each.
  for (size_t k = 0; k < best.paths.size(); ++k)
    if (best.t0[k] % G == 0) out.boundary.corners[best.t0[k] / G] = (best.paths[k].start % m + shift) % m0;
  for (const Path& q : best.paths) out.node_positions.push_back((q.start % m + shift) % m0);
  std::sort(out.node_positions.begin(), out.node_positions.end());
  return out;
}

}  // namespace uvbrush
