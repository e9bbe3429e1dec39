#include "uvbrush/cut/cut_to_disk.h"

#include "cut/cut_internal.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <tuple>
#include <set>
#include <optional>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/geometry.h"
#include "uvbrush/param/boundary.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/param/stretch.h"

namespace uvbrush {
namespace {

double edge_length(const TriMesh& m, const Connectivity& c, int e) {
  const int h = c.edge_halfedge(e);
  return (m.V.row(c.from(h)) - m.V.row(c.to(h))).norm();
}

// Edges incident to each vertex.
std::vector<std::vector<int>> vertex_edges(const Connectivity& c) {
  std::vector<std::vector<int>> ve(c.n_vertices());
  for (int e = 0; e < c.n_edges(); ++e) {
    const int h = c.edge_halfedge(e);
    ve[c.from(h)].push_back(e);
    ve[c.to(h)].push_back(e);
  }
  return ve;
}

}  // namespace

// Per-edge flags of CutOptions::avoid_edges (vertex pairs). Throws InvalidInput on a pair that is not
// an edge of the mesh.
std::vector<char> detail::avoid_flags(const Connectivity& c, const std::vector<std::array<int, 2>>& pairs) {
  std::vector<char> avoid(c.n_edges(), 0);
  auto find = [&](int a, int b) {
    if (c.out_halfedge(a) < 0) return -1;
    for (int h : c.outgoing(a))
      if (c.to(h) == b) return c.edge(h);
    return -1;
  };
  for (const auto& [a, b] : pairs) {
    const bool ok = a >= 0 && b >= 0 && a < c.n_vertices() && b < c.n_vertices();
    const int e = ok ? std::max(find(a, b), find(b, a)) : -1;
    if (e < 0) throw InvalidInput("avoid_edges: vertices " + std::to_string(a) + " and " + std::to_string(b) + " are not joined by an edge");
    avoid[e] = 1;
  }
  return avoid;
}

namespace {

// Prune: remove non-boundary edges with an endpoint of cut-degree 1, repeatedly.
void prune_dangling(const Connectivity& c, std::vector<char>& cut) {
  const auto ve = vertex_edges(c);
  std::vector<int> deg(c.n_vertices(), 0);
  for (int e = 0; e < c.n_edges(); ++e)
    if (cut[e]) ++deg[c.from(c.edge_halfedge(e))], ++deg[c.to(c.edge_halfedge(e))];
  std::vector<int> stack;
  for (int v = 0; v < c.n_vertices(); ++v)
    if (deg[v] == 1) stack.push_back(v);
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    if (deg[v] != 1) continue;
    for (int e : ve[v]) {
      if (!cut[e] || c.is_boundary_edge(e)) continue;
      cut[e] = 0;
      const int h = c.edge_halfedge(e);
      const int w = c.from(h) == v ? c.to(h) : c.from(h);
      --deg[v];
      if (--deg[w] == 1) stack.push_back(w);
      break;
    }
  }
}

// Face peeling by dual geodesic distance from the seed face, then pruning of dangling edges.
// Edges marked `avoid` are crossed first (at no distance), so they stay off the cut unless the
// topology needs them: a polygon's triangles join before anything else.
std::vector<char> peel_and_prune(const TriMesh& m, const Connectivity& c, int seed, const std::vector<char>& avoid) {
  const int nf = m.n_faces();
  Eigen::MatrixX3d centroid(nf, 3);
  for (int f = 0; f < nf; ++f)
    centroid.row(f) = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))) / 3;
  std::vector<char> in_disk(nf, 0), cut(c.n_edges(), 1);
  using Item = std::tuple<double, int, int>;  // (key, 0 for an avoided edge else 1, half-edge leaving the disk)
  std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
  auto push_face = [&](int f, double d) {
    for (int k = 0; k < 3; ++k) {
      const int h = 3 * f + k, o = c.opposite(h);
      if (o < 0 || in_disk[Connectivity::face(o)]) continue;
      if (avoid[c.edge(h)]) pq.push({d, 0, h});
      else pq.push({d + (centroid.row(f) - centroid.row(Connectivity::face(o))).norm(), 1, h});
    }
  };
  in_disk[seed] = 1;
  push_face(seed, 0);
  while (!pq.empty()) {
    const auto [d, tier, h] = pq.top();
    pq.pop();
    const int g = Connectivity::face(c.opposite(h));
    if (in_disk[g]) continue;
    in_disk[g] = 1;
    cut[c.edge(h)] = 0;
    push_face(g, d);
  }
  prune_dangling(c, cut);
  return cut;
}

// Closed genus 0: two edges at the vertex of largest angle defect, spanning the widest angle
// between non-adjacent neighbours (ALGORITHMS.md decision 11).
// Vertices are tried by decreasing defect until one has two such edges that are not `avoid`ed.
void two_edge_cut(const TriMesh& m, const Connectivity& c, std::vector<char>& cut, const std::vector<char>& avoid) {
  const Eigen::VectorXd K = angle_defect(m, c);
  std::vector<int> order;
  for (int v = 0; v < c.n_vertices(); ++v)
    if (c.out_halfedge(v) >= 0 && c.valence(v) >= 4) order.push_back(v);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return K(a) > K(b); });
  for (const bool honour_avoid : {true, false})  // the unconstrained choice when every vertex needs an avoided edge
  for (int best : order) {
    const std::vector<int> out = c.outgoing(best);
    const int d = static_cast<int>(out.size());
    double widest = -1;
    int ea = -1, eb = -1;
    for (int i = 0; i < d; ++i)
      for (int j = i + 2; j < d; ++j) {
        if (i == 0 && j == d - 1) continue;  // adjacent around the fan
        if (honour_avoid && (avoid[c.edge(out[i])] || avoid[c.edge(out[j])])) continue;
        const Eigen::Vector3d p = m.V.row(best);
        const double ang = std::acos(std::clamp(
            (Eigen::Vector3d(m.V.row(c.to(out[i]))) - p).normalized().dot((Eigen::Vector3d(m.V.row(c.to(out[j]))) - p).normalized()),
            -1.0, 1.0));
        if (ang > widest + 1e-12) widest = ang, ea = c.edge(out[i]), eb = c.edge(out[j]);
      }
    if (ea >= 0) {
      cut[ea] = cut[eb] = 1;
      return;
    }
  }
  throw InvalidInput("cut_to_disk: the genus-0 seed cut needs a vertex of valence >= 4 and this closed mesh has none (it is a tetrahedron): subdivide it first");
}

// Clearance rule R1 (ALGORITHMS.md 3.3): a degree-2 cut vertex c whose two cut edges (c,x),
// (c,y) span a face (c,x,y) is bypassed by the edge (x,y). Such faces would have all three
// corners on the disk boundary and force a chord on a side of the square. Repeats to a fixed point.
void shortcut_cut(const Connectivity& c, std::vector<char>& cut, const std::vector<char>& avoid) {
  const auto ve = vertex_edges(c);
  std::vector<int> deg(c.n_vertices(), 0);
  for (int e = 0; e < c.n_edges(); ++e)
    if (cut[e]) ++deg[c.from(c.edge_halfedge(e))], ++deg[c.to(c.edge_halfedge(e))];
  bool changed = true;
  while (changed) {
    changed = false;
    for (int f = 0; f < c.n_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int h_in = 3 * f + k, h_out = Connectivity::next(h_in), h_opp = Connectivity::prev(h_in);
        // corner vertex v = to(h_in) = from(h_out); the third edge h_opp joins the other two
        const int v = c.to(h_in);
        const int e1 = c.edge(h_in), e2 = c.edge(h_out), e3 = c.edge(h_opp);
        if (deg[v] != 2 || !cut[e1] || !cut[e2] || cut[e3] || avoid[e3] || c.is_boundary_vertex(v)) continue;
        if (c.is_boundary_edge(e1) || c.is_boundary_edge(e2)) continue;
        cut[e1] = cut[e2] = 0;
        cut[e3] = 1;
        deg[v] = 0;
        changed = true;
      }
  }
}

// Cut straightening (Gu et al. 2002; ALGORITHMS.md 3.4): every cut-path between two nodes, longest
// first, is replaced by the shortest path between its end nodes inside a two-ring band around it
// that touches no other cut vertex, when that is shorter and the mesh still slices into one disk.
// Input-boundary edges are never moved. Returns the number of paths replaced.
int straighten_cut(const TriMesh& m, const Connectivity& c, std::vector<char>& cut, const std::vector<char>& avoid) {
  const auto ve = vertex_edges(c);
  auto other = [&](int e, int v) {
    const int h = c.edge_halfedge(e);
    return c.from(h) == v ? c.to(h) : c.from(h);
  };
  auto degrees = [&] {
    std::vector<int> deg(c.n_vertices(), 0);
    for (int e = 0; e < c.n_edges(); ++e)
      if (cut[e]) ++deg[c.from(c.edge_halfedge(e))], ++deg[c.to(c.edge_halfedge(e))];
    return deg;
  };
  // Collect the paths (as edge lists) between nodes, over non-boundary cut edges.
  std::vector<int> deg = degrees();
  std::vector<char> used(c.n_edges(), 0);
  std::vector<std::vector<int>> paths;
  for (int v = 0; v < c.n_vertices(); ++v) {
    if (deg[v] == 0 || deg[v] == 2) continue;
    for (int e0 : ve[v]) {
      if (!cut[e0] || used[e0] || c.is_boundary_edge(e0)) continue;
      std::vector<int> path{e0};
      used[e0] = 1;
      int w = other(e0, v);
      while (deg[w] == 2 && !c.is_boundary_vertex(w)) {
        int next = -1;
        for (int e : ve[w])
          if (cut[e] && !used[e]) next = e;
        if (next < 0) break;
        used[next] = 1;
        path.push_back(next);
        w = other(next, w);
      }
      paths.push_back(std::move(path));
    }
  }
  auto length = [&](const std::vector<int>& p) {
    double s = 0;
    for (int e : p) s += edge_length(m, c, e);
    return s;
  };
  std::stable_sort(paths.begin(), paths.end(), [&](const auto& a, const auto& b) { return length(a) > length(b); });
  int replaced = 0;
  std::vector<char> in_band(c.n_vertices(), 0), blocked(c.n_vertices(), 0);
  std::vector<double> dist(c.n_vertices());
  std::vector<int> via(c.n_vertices());
  for (const auto& path : paths) {
    if (path.size() < 2) continue;
    // end nodes
    const int h0 = c.edge_halfedge(path.front());
    int a = c.from(h0);
    if (path.size() > 1) {
      const int h1 = c.edge_halfedge(path[1]);
      if (a == c.from(h1) || a == c.to(h1)) a = c.to(h0);
    }
    int b = a;
    for (int e : path) b = other(e, b);
    if (a == b) continue;  // a loop: left as it is
    // band: two rings of faces around the path's vertices
    std::vector<int> seeds{a};
    for (int v = a; int e : path) v = other(e, v), seeds.push_back(v);
    std::vector<int> band = seeds;
    for (int v : seeds) in_band[v] = 1;
    for (int ring = 0; ring < 2; ++ring) {
      const size_t n = band.size();
      for (size_t i = 0; i < n; ++i)
        for (int e : ve[band[i]]) {
          const int w = other(e, band[i]);
          if (!in_band[w]) in_band[w] = 1, band.push_back(w);
        }
    }
    deg = degrees();
    for (int v : band) blocked[v] = (deg[v] > 0 || c.is_boundary_vertex(v)) && v != a && v != b;
    for (size_t i = 1; i + 1 < seeds.size(); ++i) blocked[seeds[i]] = 0;  // the old path's interior may be reused
    for (int v : band) dist[v] = std::numeric_limits<double>::infinity(), via[v] = -1;
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
    dist[a] = 0;
    pq.push({0, a});
    while (!pq.empty()) {
      const auto [d, v] = pq.top();
      pq.pop();
      if (d > dist[v]) continue;
      if (v == b) break;
      for (int e : ve[v]) {
        const int w = other(e, v);
        if (!in_band[w] || blocked[w] || (cut[e] && std::find(path.begin(), path.end(), e) == path.end())) continue;
        if (avoid[e] && !cut[e]) continue;
        const double nd = d + edge_length(m, c, e);
        if (nd < dist[w]) dist[w] = nd, via[w] = e, pq.push({nd, w});
      }
    }
    const double old_len = length(path);
    if (dist[b] < old_len * (1 - 1e-9)) {
      std::vector<char> trial = cut;
      for (int e : path) trial[e] = 0;
      for (int v = b; v != a; v = other(via[v], v)) trial[via[v]] = 1;
      bool ok = true;
      try {
        slice_along(m, c, trial);
      } catch (const InvalidInput&) {
        ok = false;
      }
      if (ok) cut = std::move(trial), ++replaced;
    }
    for (int v : band) in_band[v] = 0, blocked[v] = 0;
  }
  return replaced;
}

// Dijkstra over the edges from every vertex with dist 0 in `dist` (the others +inf) to the first
// vertex with is_target(v); `cost(e)` is an edge's cost. Returns that vertex (-1 when none is
// reached); via[v] is the edge v was reached by.
template <class Cost, class Target>
int shortest_path(const Connectivity& c, const std::vector<std::vector<int>>& ve, std::vector<double>& dist,
                  std::vector<int>& via, Cost cost, Target is_target) {
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
  via.assign(c.n_vertices(), -1);
  for (int v = 0; v < c.n_vertices(); ++v)
    if (dist[v] == 0) pq.push({0, v});
  while (!pq.empty()) {
    const auto [d, v] = pq.top();
    pq.pop();
    if (d > dist[v]) continue;
    if (is_target(v)) return v;
    for (int e : ve[v]) {
      const int h = c.edge_halfedge(e);
      const int w = c.from(h) == v ? c.to(h) : c.from(h);
      const double nd = d + cost(e);
      if (nd < dist[w]) dist[w] = nd, via[w] = e, pq.push({nd, w});
    }
  }
  return -1;
}

// A greedy shortest system of loops through `base` (Erickson & Whittlesey 2005): T = shortest-path
// tree from base; C = maximum spanning tree of the dual graph over the edges not in T, by loop
// length d(u) + |uv| + d(v); the 2g edges in neither each close one loop. Cutting along T and those
// edges leaves the faces joined by the tree C, a disk; pruning drops the branches of T on no loop.
// Avoided edges cost a whole mesh's edge length more (`soft` = 0: the loops cross as few as they
// can), or `soft` times their length. Returns the cut, pruned.
std::vector<char> shortest_loops_cut(const TriMesh& m, const Connectivity& c, int base,
                                                         const std::vector<char>& avoid, double soft) {
  const auto ve = vertex_edges(c);
  const double penalty = total_edge_length(m, c);
  std::vector<double> len(c.n_edges());
  for (int e = 0; e < c.n_edges(); ++e)
    len[e] = !avoid[e] ? edge_length(m, c, e) : soft > 0 ? soft * edge_length(m, c, e) : edge_length(m, c, e) + penalty;
  std::vector<double> dist(c.n_vertices(), std::numeric_limits<double>::infinity());
  std::vector<int> via;
  dist[base] = 0;
  shortest_path(c, ve, dist, via, [&](int e) { return len[e]; }, [](int) { return false; });
  std::vector<char> in_tree(c.n_edges(), 0);
  for (int v = 0; v < c.n_vertices(); ++v)
    if (via[v] >= 0) in_tree[via[v]] = 1;
  std::vector<int> others;
  std::vector<double> loop_len(c.n_edges(), 0);
  for (int e = 0; e < c.n_edges(); ++e) {
    if (in_tree[e]) continue;
    const int h = c.edge_halfedge(e);
    loop_len[e] = dist[c.from(h)] + len[e] + dist[c.to(h)];
    others.push_back(e);
  }
  std::stable_sort(others.begin(), others.end(), [&](int a, int b) { return loop_len[a] > loop_len[b]; });
  std::vector<int> parent(m.n_faces());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int f) {
    while (parent[f] != f) f = parent[f] = parent[parent[f]];
    return f;
  };
  std::vector<char> cut(c.n_edges(), 0);
  for (int e : others) {
    const int h = c.edge_halfedge(e), o = c.opposite(h);
    const int a = find(Connectivity::face(h)), b = find(Connectivity::face(o));
    if (a != b) {
      parent[a] = b;  // in the cotree C
      continue;
    }
    cut[e] = 1;  // a loop edge: its loop runs up the tree from both ends
    for (int v : {c.from(h), c.to(h)})
      while (via[v] >= 0 && !cut[via[v]]) {
        cut[via[v]] = 1;
        const int hv = c.edge_halfedge(via[v]);
        v = c.from(hv) == v ? c.to(hv) : c.from(hv);
      }
  }
  prune_dangling(c, cut);
  return cut;
}

// A cut graph from a shortest homology basis (Erickson & Whittlesey 2005, section 5): every base
// point's greedy system of loops gives 2g candidate cycles (the two tree paths of each loop cancel
// where they share edges, leaving a simple cycle); the shortest candidates that are independent in
// Z2 homology are kept, 2g of them, wherever they are based. Their union, joined into one piece by
// shortest paths, cuts the surface into disks (it carries all of H1 and the intersection form is
// non-degenerate); the longest cut-paths between two different disks are then dropped, joining
// them, until one disk is left, and dangling branches are pruned. Homology classes are read by
// Z2 intersection with the dual loops of the first base's tree-cotree generators. Returns an
// empty cut when 2g exceeds `max_generators` or the mesh is not closed.
std::vector<char> homology_basis_cut(const TriMesh& m, const Connectivity& c, const std::vector<int>& bases,
                                     const std::vector<char>& avoid, double soft, int max_generators) {
  const int g2 = 2 * c.genus();
  if (bases.empty() || g2 == 0 || g2 > max_generators || c.n_boundary_loops() > 0) return {};
  const int W = (g2 + 63) / 64;  // words of a homology class
  const auto ve = vertex_edges(c);
  const double penalty = total_edge_length(m, c);
  const int ne = c.n_edges(), nv = c.n_vertices(), nf = c.n_faces();
  std::vector<double> len(ne);
  for (int e = 0; e < ne; ++e)
    len[e] = !avoid[e] ? edge_length(m, c, e) : soft > 0 ? soft * edge_length(m, c, e) : edge_length(m, c, e) + penalty;
  auto other = [&](int e, int v) {
    const int h = c.edge_halfedge(e);
    return c.from(h) == v ? c.to(h) : c.from(h);
  };
  // One base's tree (via, depth) and its 2g generator edges (in neither the tree nor the cotree).
  struct Tree {
    std::vector<double> dist;
    std::vector<int> via, depth, generators;
    std::vector<std::array<int, 2>> cotree;  // per face: (parent face, dual edge) in the cotree, -1 at roots
  };
  auto tree_of = [&](int base, bool want_cotree) {
    Tree t;
    t.dist.assign(nv, std::numeric_limits<double>::infinity());
    t.dist[base] = 0;
    shortest_path(c, ve, t.dist, t.via, [&](int e) { return len[e]; }, [](int) { return false; });
    std::vector<int> order(nv);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return t.dist[a] < t.dist[b]; });
    t.depth.assign(nv, 0);
    for (int v : order)
      if (t.via[v] >= 0) t.depth[v] = t.depth[other(t.via[v], v)] + 1;
    std::vector<char> in_tree(ne, 0);
    for (int v = 0; v < nv; ++v)
      if (t.via[v] >= 0) in_tree[t.via[v]] = 1;
    std::vector<int> others;
    std::vector<double> loop_len(ne, 0);
    for (int e = 0; e < ne; ++e) {
      if (in_tree[e]) continue;
      const int h = c.edge_halfedge(e);
      loop_len[e] = t.dist[c.from(h)] + len[e] + t.dist[c.to(h)];
      others.push_back(e);
    }
    std::stable_sort(others.begin(), others.end(), [&](int a, int b) { return loop_len[a] > loop_len[b]; });
    std::vector<int> parent(nf);
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int f) {
      while (parent[f] != f) f = parent[f] = parent[parent[f]];
      return f;
    };
    std::vector<std::vector<std::array<int, 2>>> adj(want_cotree ? nf : 0);
    for (int e : others) {
      const int h = c.edge_halfedge(e);
      const int fa = Connectivity::face(h), fb = Connectivity::face(c.opposite(h));
      const int a = find(fa), b = find(fb);
      if (a != b) {
        parent[a] = b;
        if (want_cotree) adj[fa].push_back({fb, e}), adj[fb].push_back({fa, e});
      } else {
        t.generators.push_back(e);
      }
    }
    if (want_cotree) {
      t.cotree.assign(nf, {-1, -1});
      std::vector<char> seen(nf, 0);
      std::vector<int> stack{0};
      seen[0] = 1;
      while (!stack.empty()) {
        const int f = stack.back();
        stack.pop_back();
        for (const auto& [g, e] : adj[f])
          if (!seen[g]) seen[g] = 1, t.cotree[g] = {f, e}, stack.push_back(g);
      }
    }
    return t;
  };
  // Classes: bit k of an edge is set when the dual loop of generator k crosses it.
  const Tree ref = tree_of(bases[0], true);
  if (static_cast<int>(ref.generators.size()) != g2) return {};
  std::vector<uint64_t> mask(static_cast<size_t>(ne) * W, 0);
  {
    std::vector<int> fdepth(nf, -1);
    std::function<int(int)> depth_of = [&](int f) {
      int d = 0;
      for (int x = f; ref.cotree[x][0] >= 0; x = ref.cotree[x][0]) ++d;
      return d;
    };
    for (int k = 0; k < g2; ++k) {
      const int e = ref.generators[k], h = c.edge_halfedge(e);
      const uint64_t bit = uint64_t{1} << (k % 64);
      mask[static_cast<size_t>(e) * W + k / 64] ^= bit;
      int fa = Connectivity::face(h), fb = Connectivity::face(c.opposite(h));
      if (fdepth[fa] < 0) fdepth[fa] = depth_of(fa);
      if (fdepth[fb] < 0) fdepth[fb] = depth_of(fb);
      int da = fdepth[fa], db = fdepth[fb];
      while (fa != fb) {
        if (da >= db) mask[static_cast<size_t>(ref.cotree[fa][1]) * W + k / 64] ^= bit, fa = ref.cotree[fa][0], --da;
        else mask[static_cast<size_t>(ref.cotree[fb][1]) * W + k / 64] ^= bit, fb = ref.cotree[fb][0], --db;
      }
    }
  }
  // Candidates: from each base, the simple cycle of every edge off its tree whose class is not
  // zero (the two tree paths cancel above their lowest common ancestor); a base's own greedy keeps
  // at most 2g of them (a cycle dependent on shorter cycles of the same base is dependent on the
  // global greedy's choice too).
  struct Cycle {
    double length = 0;
    std::vector<int> edges;
    std::vector<uint64_t> cls;
  };
  // Z2 elimination: reduces `r` by `basis` and adds it when independent; true when added.
  auto independent_add = [&](std::vector<std::vector<uint64_t>>& basis, std::vector<int>& lead, std::vector<uint64_t> r) {
    for (size_t i = 0; i < basis.size(); ++i)
      if (r[lead[i] / 64] >> (lead[i] % 64) & 1)
        for (int k = 0; k < W; ++k) r[k] ^= basis[i][k];
    int top = -1;
    for (int k = 0; k < g2 && top < 0; ++k)
      if (r[k / 64] >> (k % 64) & 1) top = k;
    if (top < 0) return false;
    basis.push_back(std::move(r));
    lead.push_back(top);
    return true;
  };
  std::vector<Cycle> cand;
  for (size_t bi = 0; bi < bases.size(); ++bi) {
    const Tree t = bi == 0 ? ref : tree_of(bases[bi], false);
    std::vector<int> order(nv);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return t.dist[a] < t.dist[b]; });
    std::vector<uint64_t> pc(static_cast<size_t>(nv) * W, 0);  // class of the tree path from the base
    std::vector<char> in_tree(ne, 0);
    for (int v : order)
      if (t.via[v] >= 0) {
        in_tree[t.via[v]] = 1;
        const int p = other(t.via[v], v);
        for (int k = 0; k < W; ++k) pc[static_cast<size_t>(v) * W + k] = pc[static_cast<size_t>(p) * W + k] ^ mask[static_cast<size_t>(t.via[v]) * W + k];
      }
    std::vector<Cycle> mine;
    for (int e = 0; e < ne; ++e) {
      if (in_tree[e]) continue;
      int u = c.from(c.edge_halfedge(e)), v = c.to(c.edge_halfedge(e));
      Cycle cy;
      cy.cls.assign(W, 0);
      bool zero = true;
      for (int k = 0; k < W; ++k)
        zero &= (cy.cls[k] = pc[static_cast<size_t>(u) * W + k] ^ pc[static_cast<size_t>(v) * W + k] ^ mask[static_cast<size_t>(e) * W + k]) == 0;
      if (zero) continue;
      cy.edges.push_back(e);
      while (u != v) {  // climb to the lowest common ancestor
        int& w = t.depth[u] >= t.depth[v] ? u : v;
        cy.edges.push_back(t.via[w]);
        w = other(t.via[w], w);
      }
      for (int x : cy.edges) cy.length += len[x];
      mine.push_back(std::move(cy));
    }
    std::stable_sort(mine.begin(), mine.end(), [](const Cycle& a, const Cycle& b) { return a.length < b.length; });
    std::vector<std::vector<uint64_t>> basis;
    std::vector<int> lead;
    for (Cycle& cy : mine) {
      if (static_cast<int>(basis.size()) == g2) break;
      if (independent_add(basis, lead, cy.cls)) cand.push_back(std::move(cy));
    }
  }
  std::stable_sort(cand.begin(), cand.end(), [](const Cycle& a, const Cycle& b) { return a.length < b.length; });
  // Greedy: the shortest candidates independent in Z2.
  std::vector<std::vector<uint64_t>> basis;
  std::vector<int> lead;
  std::vector<char> cut(ne, 0);
  for (const Cycle& cy : cand) {
    if (static_cast<int>(basis.size()) == g2) break;
    if (!independent_add(basis, lead, cy.cls)) continue;
    for (int x : cy.edges) cut[x] = 1;
  }
  if (static_cast<int>(basis.size()) != g2) return {};
  // Join the union into one piece: repeatedly the shortest path from the piece with the most
  // edges to any other piece.
  std::vector<int> vparent(nv);
  auto vfind = [&](int v) {
    while (vparent[v] != v) v = vparent[v] = vparent[vparent[v]];
    return v;
  };
  for (;;) {
    std::iota(vparent.begin(), vparent.end(), 0);
    std::vector<char> on(nv, 0);
    for (int e = 0; e < ne; ++e)
      if (cut[e]) {
        const int h = c.edge_halfedge(e);
        on[c.from(h)] = on[c.to(h)] = 1;
        vparent[vfind(c.from(h))] = vfind(c.to(h));
      }
    std::vector<int> size(nv, 0);
    int roots = 0;
    for (int v = 0; v < nv; ++v)
      if (on[v] && size[vfind(v)]++ == 0) ++roots;
    if (roots <= 1) break;
    const int main = vfind(static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin()));
    std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
    std::vector<int> via;
    for (int v = 0; v < nv; ++v)
      if (on[v] && vfind(v) == main) dist[v] = 0;
    const int hit = shortest_path(c, ve, dist, via, [&](int e) { return len[e]; },
                                  [&](int v) { return on[v] && vfind(v) != main; });
    if (hit < 0) return {};
    for (int v = hit; via[v] >= 0; v = other(via[v], v)) cut[via[v]] = 1;  // the sources have none
  }
  // Merge the disks: drop the longest cut-path (chain between vertices of cut degree != 2) whose
  // two sides lie in different disks, prune, repeat.
  for (;;) {
    std::vector<int> fparent(nf);
    std::iota(fparent.begin(), fparent.end(), 0);
    auto ffind = [&](int f) {
      while (fparent[f] != f) f = fparent[f] = fparent[fparent[f]];
      return f;
    };
    for (int e = 0; e < ne; ++e)
      if (!cut[e]) {
        const int h = c.edge_halfedge(e);
        fparent[ffind(Connectivity::face(h))] = ffind(Connectivity::face(c.opposite(h)));
      }
    std::vector<int> deg(nv, 0);
    for (int e = 0; e < ne; ++e)
      if (cut[e]) ++deg[c.from(c.edge_halfedge(e))], ++deg[c.to(c.edge_halfedge(e))];
    std::vector<char> used(ne, 0);
    double best = -1;
    std::vector<int> best_path;
    auto consider = [&](std::vector<int> path) {
      const int h = c.edge_halfedge(path.front());
      if (ffind(Connectivity::face(h)) == ffind(Connectivity::face(c.opposite(h)))) return;
      double l = 0;
      for (int x : path) l += len[x];
      if (l > best) best = l, best_path = std::move(path);
    };
    for (int v = 0; v < nv; ++v) {
      if (deg[v] == 0 || deg[v] == 2) continue;
      for (int e0 : ve[v]) {
        if (!cut[e0] || used[e0]) continue;
        std::vector<int> path{e0};
        used[e0] = 1;
        for (int w = other(e0, v); deg[w] == 2;) {
          int next = -1;
          for (int x : ve[w])
            if (cut[x] && !used[x]) next = x;
          if (next < 0) break;
          used[next] = 1;
          path.push_back(next);
          w = other(next, w);
        }
        consider(std::move(path));
      }
    }
    for (int e = 0; e < ne; ++e)  // closed chains without a node (a lone cycle)
      if (cut[e] && !used[e]) {
        std::vector<int> path{e};
        used[e] = 1;
        for (int w = c.to(c.edge_halfedge(e));;) {
          int next = -1;
          for (int x : ve[w])
            if (cut[x] && !used[x]) next = x;
          if (next < 0) break;
          used[next] = 1;
          path.push_back(next);
          w = other(next, w);
        }
        consider(std::move(path));
      }
    if (best < 0) break;
    for (int x : best_path) cut[x] = 0;
    prune_dangling(c, cut);
  }
  return cut;
}

// Cut tightening: every cut-path (a chain between cut vertices of degree != 2, no input-boundary
// edge on it), longest first, is taken off the cut, which leaves an annulus, and replaced by the
// shortest path across that annulus (from any point of one boundary to any point of the other)
// when that is shorter and the mesh still slices into one disk. The chain's end nodes may move:
// the new path starts and ends wherever the annulus is narrowest. Passes over the chains repeat
// until one replaces nothing; at most `max_steps` replacements. Each trial costs the cut's size plus
// the Dijkstra ball of the chain's length (an accepted one also slices the mesh once to check the
// disk). `progress` (may be null, may throw to cancel) is called before each trial. Returns the
// replacements.
int tighten_cut(const TriMesh& m, const Connectivity& c, std::vector<char>& cut, const std::vector<char>& avoid,
                double soft, int max_steps, const std::function<void(const std::string&, double)>& progress) {
  const int ne = c.n_edges(), nv = c.n_vertices(), nh = 3 * c.n_faces();
  const auto ve = vertex_edges(c);
  const double penalty = total_edge_length(m, c);
  std::vector<double> len(ne);
  for (int e = 0; e < ne; ++e)
    len[e] = !avoid[e] ? edge_length(m, c, e) : soft > 0 ? soft * edge_length(m, c, e) : edge_length(m, c, e) + penalty;
  auto other = [&](int e, int v) {
    const int h = c.edge_halfedge(e);
    return c.from(h) == v ? c.to(h) : c.from(h);
  };
  std::vector<int> deg(nv, 0);
  for (int e = 0; e < ne; ++e)
    if (cut[e]) ++deg[c.from(c.edge_halfedge(e))], ++deg[c.to(c.edge_halfedge(e))];
  // Changes of a trial, undone when it is refused.
  std::vector<int> changed;
  auto set = [&](int e, char v) {
    if (cut[e] == v) return;
    cut[e] = v;
    const int d = v ? 1 : -1;
    deg[c.from(c.edge_halfedge(e))] += d, deg[c.to(c.edge_halfedge(e))] += d;
    changed.push_back(e);
  };
  auto undo = [&] {
    for (auto it = changed.rbegin(); it != changed.rend(); ++it) {
      const int e = *it;
      const int d = cut[e] ? -1 : 1;
      cut[e] = !cut[e];
      deg[c.from(c.edge_halfedge(e))] += d, deg[c.to(c.edge_halfedge(e))] += d;
    }
    changed.clear();
  };
  auto prune_from = [&](std::vector<int> stack) {  // dangling branches reached from these vertices
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      if (deg[v] != 1) continue;
      for (int e : ve[v])
        if (cut[e] && !c.is_boundary_edge(e)) {
          set(e, 0);
          stack.push_back(other(e, v));
          break;
        }
    }
  };
  auto chains = [&] {
    std::vector<char> used(ne, 0);
    std::vector<std::pair<double, std::vector<int>>> out;
    for (int v = 0; v < nv; ++v) {
      if (deg[v] == 0 || deg[v] == 2) continue;
      for (int e0 : ve[v]) {
        if (!cut[e0] || used[e0]) continue;
        std::vector<int> path{e0};
        used[e0] = 1;
        for (int w = other(e0, v); deg[w] == 2;) {
          int next = -1;
          for (int x : ve[w])
            if (cut[x] && !used[x]) next = x;
          if (next < 0) break;
          used[next] = 1;
          path.push_back(next);
          w = other(next, w);
        }
        double l = 0;
        bool boundary = false;
        for (int x : path) l += len[x], boundary |= c.is_boundary_edge(x);
        if (!boundary) out.emplace_back(l, std::move(path));
      }
    }
    std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    return out;
  };
  // The boundary side in face(h) of a cut half-edge h is followed by the first cut half-edge met
  // turning around to(h) through uncut edges.
  auto next_side = [&](int h) {
    int x = Connectivity::next(h);
    while (!cut[c.edge(x)]) x = Connectivity::next(c.opposite(x));
    return x;
  };
  constexpr int kSource = std::numeric_limits<int>::min();  // via[] of a start corner
  std::vector<double> dist(nh, std::numeric_limits<double>::infinity());
  std::vector<int> via(nh, kSource), side(nh, -1), corner(nh, -1), touched;
  int stamp = 0, replaced = 0;
  std::set<std::vector<int>> failed;  // chains (sorted edges) that could not be shortened
  for (bool moved = true; moved && replaced < max_steps;) {
    moved = false;
    std::vector<int> edges;  // the cut at the start of the pass; a trial adds only its path
    for (int e = 0; e < ne; ++e)
      if (cut[e]) edges.push_back(e);
    for (const auto& [old_len, path] : chains()) {
      if (replaced >= max_steps) break;
      bool whole = true;
      for (int e : path) whole &= cut[e] != 0;
      if (!whole) continue;  // an earlier replacement of this pass took it
      if (progress) progress("cut", 0.1);  // a job's cancellation reaches every trial
      std::vector<int> key = path;
      std::sort(key.begin(), key.end());
      if (failed.count(key)) continue;  // tried in an earlier pass (the annulus differs only far away)
      changed.clear();
      for (int e : path) set(e, 0);
      prune_from({c.from(c.edge_halfedge(path.front())), c.to(c.edge_halfedge(path.front())),
                  c.from(c.edge_halfedge(path.back())), c.to(c.edge_halfedge(path.back()))});
      double removed = 0;
      for (int e : changed) removed += len[e];
      // Trace the boundary loops left; an annulus has two (labels 2 stamp and 2 stamp + 1).
      ++stamp;
      int loops = 0;
      std::vector<int> sides;
      for (int e : edges) {
        if (!cut[e]) continue;
        const int h0 = c.edge_halfedge(e);
        for (int h : {h0, c.opposite(h0)}) {
          if (h < 0 || side[h] >> 1 == stamp) continue;
          if (++loops > 2) break;
          for (int x = h; side[x] >> 1 != stamp; x = next_side(x)) {
            side[x] = 2 * stamp + loops - 1;
            corner[x] = corner[Connectivity::next(x)] = side[x];
            sides.push_back(x);
          }
        }
        if (loops > 2) break;
      }
      if (loops != 2) {
        undo();
        failed.insert(std::move(key));
        continue;
      }
      using Item = std::pair<double, int>;
      std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
      for (int x : sides)
        if (side[x] == 2 * stamp)
          for (int y : {x, Connectivity::next(x)})
            if (dist[y] > 0) dist[y] = 0, pq.push({0, y}), touched.push_back(y);
      auto relax = [&](int x, double nd, int from) {
        if (nd < dist[x]) {
          if (std::isinf(dist[x])) touched.push_back(x);
          dist[x] = nd, via[x] = from, pq.push({nd, x});
        }
      };
      int hit = -1;
      while (!pq.empty()) {
        const auto [d, h] = pq.top();
        pq.pop();
        if (d > dist[h]) continue;
        if (d > 0 && corner[h] == 2 * stamp + 1) { hit = h; break; }
        if (d >= old_len) break;
        const int o = c.opposite(h), p = Connectivity::prev(h), op = c.opposite(p);
        if (o >= 0 && !cut[c.edge(h)]) {
          relax(Connectivity::next(o), d, -1 - h);             // same wedge, across edge(h)
          relax(Connectivity::next(h), d + len[c.edge(h)], h);  // along edge(h) to its far end
        }
        if (op >= 0 && !cut[c.edge(p)]) relax(op, d, -1 - h);  // same wedge, across edge(prev(h))
      }
      double added = 0;
      if (hit >= 0) {
        for (int x = hit; via[x] != kSource;) {
          if (via[x] >= 0) {
            added += len[c.edge(via[x])], set(c.edge(via[x]), 1), x = via[x];
          } else {
            x = -1 - via[x];
          }
        }
      }
      for (int x : touched) dist[x] = std::numeric_limits<double>::infinity(), via[x] = kSource;
      touched.clear();
      bool ok = hit >= 0 && added < removed * (1 - 1e-9);
      if (ok) {
        try {
          slice_along(m, c, cut);
        } catch (const InvalidInput&) {
          ok = false;
        }
      }
      if (!ok) {
        undo();
        failed.insert(std::move(key));
        continue;
      }
      for (int e : changed)
        if (cut[e]) edges.push_back(e);
      changed.clear();
      ++replaced;
      moved = true;
    }
  }
  return replaced;
}


// The edges of a requested seam: the edge (a, b), or else the shortest edge path from a to b.
// Empty when a and b are not connected.
std::vector<int> seam_path(const TriMesh& m, const Connectivity& c, const std::vector<std::vector<int>>& ve, int a, int b) {
  for (int e : ve[a]) {
    const int h = c.edge_halfedge(e);
    if ((c.from(h) == a ? c.to(h) : c.from(h)) == b) return {e};
  }
  std::vector<double> dist(c.n_vertices(), std::numeric_limits<double>::infinity());
  std::vector<int> via;
  dist[a] = 0;
  std::vector<int> path;
  if (shortest_path(c, ve, dist, via, [&](int e) { return edge_length(m, c, e); }, [&](int v) { return v == b; }) < 0)
    return path;
  for (int v = b; v != a;) {
    const int e = via[v];
    path.push_back(e);
    const int h = c.edge_halfedge(e);
    v = c.from(h) == v ? c.to(h) : c.from(h);
  }
  return path;
}

// User seams (CutOptions::seams): each seam's edges go onto the cut in path order, except an edge
// whose ends the cut already joins (it would close a loop and cut a piece off the disk); a seam
// apart from the cut is joined to it by the shortest path (avoided edges cost a whole mesh's edge
// length). A seam is honoured when all its edges end on the cut. Returns the refused seams.
std::vector<int> add_seams(const TriMesh& m, const Connectivity& c, std::vector<char>& cut, const std::vector<char>& avoid,
                           const std::vector<std::array<int, 2>>& seams) {
  const auto ve = vertex_edges(c);
  const double avoid_cost = total_edge_length(m, c);
  std::vector<int> parent(c.n_vertices());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  auto ends = [&](int e) { return std::array<int, 2>{c.from(c.edge_halfedge(e)), c.to(c.edge_halfedge(e))}; };
  std::vector<char> on_cut(c.n_vertices(), 0);
  auto add = [&](int e) {
    const auto [u, v] = ends(e);
    cut[e] = 1;
    on_cut[u] = on_cut[v] = 1;
    parent[find(u)] = find(v);
  };
  for (int e = 0; e < c.n_edges(); ++e)
    if (cut[e]) add(e);
  std::vector<int> refused;
  for (size_t i = 0; i < seams.size(); ++i) {
    const auto [a, b] = seams[i];
    if (a < 0 || b < 0 || a >= c.n_vertices() || b >= c.n_vertices() || a == b)
      throw InvalidInput("seams: pair " + std::to_string(i) + " (" + std::to_string(a) + ", " + std::to_string(b) +
                         ") does not name two vertices of the mesh");
    const std::vector<int> path = seam_path(m, c, ve, a, b);
    bool whole = !path.empty();
    for (int e : path) {
      if (cut[e]) continue;
      const auto [u, v] = ends(e);
      if (on_cut[u] && on_cut[v] && find(u) == find(v)) {
        whole = false;  // would close a loop
        continue;
      }
      add(e);
    }
    if (!whole) refused.push_back(static_cast<int>(i));
  }
  // Join every piece of cut that the seams left apart to the main cut (the one with the most edges).
  std::vector<int> size(c.n_vertices(), 0);
  for (int e = 0; e < c.n_edges(); ++e)
    if (cut[e]) ++size[find(ends(e)[0])];
  const int main = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
  for (;;) {
    std::vector<double> dist(c.n_vertices(), std::numeric_limits<double>::infinity());
    std::vector<int> via;
    bool apart = false;
    for (int v = 0; v < c.n_vertices(); ++v)
      if (on_cut[v] && find(v) != find(main)) dist[v] = 0, apart = true;
    if (!apart) break;
    const int hit = shortest_path(
        c, ve, dist, via, [&](int e) { return edge_length(m, c, e) + (avoid[e] ? avoid_cost : 0.0); },
        [&](int v) { return on_cut[v] && find(v) == find(main); });
    if (hit < 0) break;  // cannot happen on a connected mesh
    for (int v = hit; via[v] >= 0;) {
      const int e = via[v];
      const auto [p, q] = ends(e);
      v = p == v ? q : p;
      add(e);
      if (dist[v] == 0) break;
    }
  }
  return refused;
}

}  // namespace

Disk slice_along(const TriMesh& mesh, const Connectivity& conn, const std::vector<char>& is_cut,
                 std::unique_ptr<Connectivity>* disk_conn) {
  const int nv = mesh.n_vertices();
  Disk d;
  // corner_wedge[h] = wedge of the corner of face(h) at from(h).
  std::vector<int> corner_wedge(conn.n_halfedges(), -1);
  std::vector<int> out;
  for (int v = 0; v < nv; ++v) {
    if (conn.out_halfedge(v) < 0) continue;
    conn.outgoing(v, out);
    const int n = static_cast<int>(out.size());
    int start = 0;
    if (!conn.is_boundary_vertex(v))
      for (int i = 0; i < n; ++i)
        if (is_cut[conn.edge(out[i])]) { start = i; break; }
    int wedge = -1;
    for (int k = 0; k < n; ++k) {
      const int h = out[(start + k) % n];
      if (k == 0 || is_cut[conn.edge(h)]) {
        wedge = static_cast<int>(d.wedge_vertex.size());
        d.wedge_vertex.push_back(v);
      }
      corner_wedge[h] = wedge;
    }
  }
  d.mesh.V.resize(static_cast<Eigen::Index>(d.wedge_vertex.size()), 3);
  for (size_t w = 0; w < d.wedge_vertex.size(); ++w) d.mesh.V.row(static_cast<Eigen::Index>(w)) = mesh.V.row(d.wedge_vertex[w]);
  d.mesh.F.resize(mesh.n_faces(), 3);
  for (int f = 0; f < mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) d.mesh.F(f, k) = corner_wedge[3 * f + k];
  auto dc = std::make_unique<Connectivity>(d.mesh.F, d.mesh.n_vertices());
  if (dc->n_boundary_loops() != 1 || dc->euler_characteristic() != 1 || dc->n_components() != 1)
    throw InvalidInput("slice: the cut does not open the mesh into one disk (got " + std::to_string(dc->n_boundary_loops()) +
                       " loops, chi " + std::to_string(dc->euler_characteristic()) + ")");
  d.loop = dc->boundary_loops()[0];
  if (disk_conn) *disk_conn = std::move(dc);
  return d;
}

InitialCut parse_initial_cut(const std::string& name) {
  if (name == "auto") return InitialCut::Auto;
  if (name == "peel") return InitialCut::Peel;
  if (name == "loops") return InitialCut::Loops;
  throw InvalidInput("initial cut '" + name + "' is not auto, peel or loops");
}

const char* to_string(InitialCut c) {
  switch (c) {
    case InitialCut::Auto: return "auto";
    case InitialCut::Peel: return "peel";
    case InitialCut::Loops: return "loops";
  }
  return "auto";
}

namespace {
void figures(const TriMesh& mesh, const Connectivity& conn, const std::vector<char>& avoid, CutResult& r);
}  // namespace

CutResult cut_to_disk(const TriMesh& mesh, const Connectivity& conn, const CutOptions& o) {
  return detail::cut_to_disk(mesh, conn, o, nullptr);
}

CutResult detail::cut_to_disk(const TriMesh& mesh, const Connectivity& conn, const CutOptions& o,
                              std::shared_ptr<PreparedConvexMap>* keep_solver) {
  require(conn.n_components() == 1, "cut_to_disk",
          "mesh has " + std::to_string(conn.n_components()) + " connected components (expected 1)");
  require(o.seed_face >= 0 && o.seed_face < mesh.n_faces(), "cut_to_disk", "seed face out of range");
  CutResult r;
  const std::vector<char> avoid = detail::avoid_flags(conn, o.avoid_edges);
  r.is_cut = peel_and_prune(mesh, conn, o.seed_face, avoid);
  const int b = conn.n_boundary_loops(), g = conn.genus();
  const int n_cut = static_cast<int>(std::count(r.is_cut.begin(), r.is_cut.end(), 1));
  if (b == 0 && n_cut == 0) {
    two_edge_cut(mesh, conn, r.is_cut, avoid);
  } else {
    shortcut_cut(conn, r.is_cut, avoid);
    if (g > 0 || b > 1) {
      r.straightened_paths = straighten_cut(mesh, conn, r.is_cut, avoid);
      shortcut_cut(conn, r.is_cut, avoid);
      r.tightened_paths = tighten_cut(mesh, conn, r.is_cut, avoid, o.avoid_soft, o.tighten_steps, o.on_progress);
      shortcut_cut(conn, r.is_cut, avoid);
    }
  }
  // The circle map of a disk with circle_rounds Yoshizawa rounds (as each augmentation trial):
  // returns its L2 (infinity when screened out) and the first solve's L2 in *first. With `keep`,
  // the analysed system stays in *keep with the mean-value factorisation stashed.
  // `dconn` is the disk's connectivity when the slice kept it (null: built here). `order_in`
  // (input vertex ids, may be null) is the elimination order to analyse with: a trial's system
  // is the accepted disk's without the path's vertices, so that disk's order serves it and no
  // fill-reducing ordering is computed (an order restricted to fewer rows makes no more fill).
  // `order_out` (may be null) receives this analysis's order, as input vertex ids.
  // `stash`: *keep also holds the mean-value factorisation (the first disk's, whose square map
  // may start from it); a trial's kept system is its analysis only (the factors' memory is not
  // held through the next trials).
  auto circle_l2 = [&](const Disk& d, std::unique_ptr<Connectivity> dconn, Eigen::MatrixX2d* uv, double* first,
                       double screen_above, std::shared_ptr<PreparedConvexMap>* keep, bool stash,
                       const std::vector<int>* order_in, std::vector<int>* order_out) {
    auto prep = std::make_shared<PreparedConvexMap>();
    prep->conn = dconn ? std::move(dconn) : std::make_unique<Connectivity>(d.mesh.F, d.mesh.n_vertices());
    const Connectivity& dc = *prep->conn;
    const BoundaryUv bu = circle_boundary(d.mesh, d.loop);
    StretchOptions so = o.stretch;
    so.on_round = {};
    so.max_iterations = o.circle_rounds;
    so.polish_steps = 0;  // a trial's proxy: the reweighting rounds only
    so.screen_above = screen_above;
    const std::vector<int> wedge_order = order_in ? interior_wedge_order(d, *order_in) : std::vector<int>{};
    prep->solver = std::make_unique<ConvexMapSolver>(d.mesh, dc, d.loop, so.backend, order_in ? &wedge_order : nullptr);
    if (order_out) {
      *order_out = prep->solver->vertex_order();
      for (int& w : *order_out) w = d.wedge_vertex[w];
    }
    if (keep && stash) so.on_round = [&](int k, double, bool) { if (k == 0) prep->solver->stash_factorization(); };
    StretchResult s;
    try {
      s = minimize_stretch(d.mesh, *prep->solver, convex_weights(d.mesh, dc, so.start), bu.uv, so, dc);
    } catch (const SolverFailure&) {
      // No usable circle map: squeezed past double precision (a closed mesh of 350k faces with
      // its two-edge seed cut) or a singular system. Infinitely stretched: a trial is rejected,
      // and a first map sends the augmentation toward the farthest vertex instead.
      uv->resize(0, 2);
      *first = std::numeric_limits<double>::infinity();
      return std::numeric_limits<double>::infinity();
    }
    prep->solver->release_factorization();
    if (keep) *keep = std::move(prep);
    *uv = s.uv;
    *first = s.l2_history.front();
    return s.screened_out ? std::numeric_limits<double>::infinity() : s.l2_stretch;
  };
  CutResult loops;  // the shortest-loops candidate, when it differs from the peeling's cut
  bool have_loops = false;
  std::function<double(const std::vector<char>&)> circle_proxy;
  if (b == 0 && g > 0 && o.initial != InitialCut::Peel) {
    // Shortest systems of loops from a few base points (the seed face's first vertex, then each
    // vertex farthest from those before), straightened like the peeling's; the shortest wins, and
    // it replaces the peeling's cut when shorter (InitialCut::Auto) or always (Loops).
    const auto ve = vertex_edges(conn);
    const double penalty = total_edge_length(mesh, conn);
    auto length = [&](const std::vector<char>& cut) {
      double t = 0;
      for (int e = 0; e < conn.n_edges(); ++e)
        if (cut[e])
          t += !avoid[e] ? edge_length(mesh, conn, e) : o.avoid_soft > 0 ? o.avoid_soft * edge_length(mesh, conn, e) : edge_length(mesh, conn, e) + penalty;
      return t;
    };
    std::vector<double> far(mesh.n_vertices(), std::numeric_limits<double>::infinity());
    int base = mesh.F(o.seed_face, 0);
    std::vector<char> best;
    double best_len = std::numeric_limits<double>::infinity();
    int best_tightened = 0;
    std::vector<int> bases;
    const int n_bases = std::max(o.loop_bases, o.homology_bases);
    std::vector<char> ew;  // the shortest of the per-base systems
    double ew_len = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n_bases && base >= 0; ++k) {
      if (o.on_progress) o.on_progress("cut", 0.1 * k / n_bases);
      bases.push_back(base);
      if (k < o.loop_bases) {
        std::vector<char> cut = shortest_loops_cut(mesh, conn, base, avoid, o.avoid_soft);
        shortcut_cut(conn, cut, avoid);
        straighten_cut(mesh, conn, cut, avoid);
        shortcut_cut(conn, cut, avoid);
        const double len = length(cut);
        if (len < ew_len) ew_len = len, ew = std::move(cut);
      }
      // Next base: the vertex farthest (by edge paths) from every base so far.
      std::vector<double> d(mesh.n_vertices(), std::numeric_limits<double>::infinity());
      d[base] = 0;
      std::vector<int> via;
      shortest_path(conn, ve, d, via, [&](int e) { return edge_length(mesh, conn, e); }, [](int) { return false; });
      base = -1;
      double farthest = 0;
      for (int v = 0; v < mesh.n_vertices(); ++v) {
        far[v] = std::min(far[v], d[v]);
        if (std::isfinite(far[v]) && far[v] > farthest) farthest = far[v], base = v;
      }
    }
    std::vector<std::vector<char>> candidates;
    if (!ew.empty()) candidates.push_back(std::move(ew));
    if (o.homology_bases > 0) {
      std::vector<char> cut = homology_basis_cut(mesh, conn, bases, avoid, o.avoid_soft, 512);
      if (!cut.empty()) {
        shortcut_cut(conn, cut, avoid);
        straighten_cut(mesh, conn, cut, avoid);
        shortcut_cut(conn, cut, avoid);
        candidates.push_back(std::move(cut));
      }
    }
    // The shorter of the two is tightened (tightening both and keeping the shorter gained < 1 %
    // on the shared meshes with handles at twice the cost).
    for (auto& cut : candidates) {
      const double len = length(cut);
      if (len < best_len) best_len = len, best = std::move(cut);
    }
    if (!best.empty()) {
      best_tightened = tighten_cut(mesh, conn, best, avoid, o.avoid_soft, o.tighten_steps, o.on_progress);
      shortcut_cut(conn, best, avoid);
    }
    // Auto: the loops replace the peeling's cut when their circle map (mean value start, then
    // circle_rounds Yoshizawa rounds, as each augmentation trial) stretches less; a shorter cut
    // alone is not enough (fertility: 6 % shorter, but 8 loops through one base point crowd it).
    auto circle_l2_of = [&](const std::vector<char>& cut) {
      try {
        Eigen::MatrixX2d uv;
        double first = 0;
        std::unique_ptr<Connectivity> dconn;
        const Disk d = slice_along(mesh, conn, cut, &dconn);
        return circle_l2(d, std::move(dconn), &uv, &first, std::numeric_limits<double>::infinity(), nullptr, false, nullptr, nullptr);
      } catch (const InvalidInput&) {  // not one disk: no candidate (a job's cancel goes through)
        return std::numeric_limits<double>::infinity();
      } catch (const SolverFailure&) {
        return std::numeric_limits<double>::infinity();
      } catch (const std::bad_alloc&) {
        return std::numeric_limits<double>::infinity();
      }
    };
    if (!best.empty() && best != r.is_cut) {
      loops.is_cut = std::move(best);
      loops.tightened_paths = best_tightened;
      loops.initial = InitialCut::Loops;
      have_loops = true;
    }
    circle_proxy = circle_l2_of;
  }
  // The augmentation's path (ALGORITHMS.md 3.5): the shortest edge path from `start` through
  // vertices off the cut to the first cut vertex (avoided edges cost the whole edge length);
  // empty when nothing on the cut can be reached.
  const auto ve_all = vertex_edges(conn);
  const double avoid_cost = total_edge_length(mesh, conn);
  auto path_to_cut = [&](int start, const std::vector<char>& on_cut) {
    std::vector<double> dist(mesh.n_vertices(), std::numeric_limits<double>::infinity());
    std::vector<int> via(mesh.n_vertices(), -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
    dist[start] = 0;
    pq.push({0, start});
    int hit = -1;
    while (!pq.empty()) {
      const auto [dv, v] = pq.top();
      pq.pop();
      if (dv > dist[v]) continue;
      if (on_cut[v]) { hit = v; break; }
      for (int e : ve_all[v]) {
        const int h = conn.edge_halfedge(e);
        const int w = conn.from(h) == v ? conn.to(h) : conn.from(h);
        const double nd = dv + edge_length(mesh, conn, e) + (avoid[e] ? avoid_cost : 0.0);
        if (nd < dist[w]) dist[w] = nd, via[w] = e, pq.push({nd, w});
      }
    }
    std::vector<int> path;
    for (int v = hit; hit >= 0 && v != start;) {
      const int e = via[v];
      path.push_back(e);
      const int h = conn.edge_halfedge(e);
      v = conn.from(h) == v ? conn.to(h) : conn.from(h);
    }
    return path;
  };
  // The vertex off the cut farthest (by edge paths) from it; -1 when every vertex is on it.
  auto farthest_from_cut = [&](const std::vector<char>& on_cut) {
    std::vector<double> dist(mesh.n_vertices(), std::numeric_limits<double>::infinity());
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
    for (int v = 0; v < mesh.n_vertices(); ++v)
      if (on_cut[v]) dist[v] = 0, pq.push({0, v});
    int far_v = -1;
    double far_d = 0;
    while (!pq.empty()) {
      const auto [dv, v] = pq.top();
      pq.pop();
      if (dv > dist[v]) continue;
      if (dv > far_d) far_d = dv, far_v = v;
      for (int e : ve_all[v]) {
        const int h = conn.edge_halfedge(e);
        const int w = conn.from(h) == v ? conn.to(h) : conn.from(h);
        const double nd = dv + edge_length(mesh, conn, e) + (avoid[e] ? avoid_cost : 0.0);
        if (nd < dist[w]) dist[w] = nd, pq.push({nd, w});
      }
    }
    return far_v;
  };
  // Hierarchical augmentation (CutOptions::coarse_above): the coarse copy's cut decides which
  // vertices the paths start from, once for every candidate cut.
  struct CoarsePlan {
    int faces = 0;  // 0: no plan (the copy could not be made smaller or cut): full-size trials
    std::vector<int> starts;
    std::vector<double> l2;
  };
  std::optional<CoarsePlan> coarse_plan;
  auto plan_on_coarse_copy = [&]() {
    CoarsePlan p;
    CoarseCopy cc = coarse_copy(mesh, o.coarse_faces);
    if (cc.mesh.n_faces() > 0.6 * mesh.n_faces()) return p;
    CutOptions co = o;
    co.coarse_above = -1;
    co.on_augment = {};
    co.seed_face = 0;
    CutResult cr;
    try {
      const Connectivity cconn(cc.mesh.F, cc.mesh.n_vertices());
      if (cconn.n_components() != 1 || cconn.genus() != g || cconn.n_boundary_loops() != b) return p;
      cr = detail::cut_to_disk(cc.mesh, cconn, co, nullptr);
    } catch (const InvalidInput& e) {
      return p;
    } catch (const SolverFailure& e) {
      return p;
    }
    p.faces = cc.mesh.n_faces();
    for (int v : cr.augment_starts) p.starts.push_back(cc.fine_vertex[v]);
    p.l2 = cr.augment_l2;
    return p;
  };
  // Seams, slicing and augmentation of one candidate cut; returns its final circle L2 (NaN when
  // augmentation is off).
  auto finish = [&](CutResult& cr, std::shared_ptr<PreparedConvexMap>* keep) {
    double final_l2 = std::numeric_limits<double>::quiet_NaN();
    if (!o.seams.empty()) {
      cr.seams_refused = add_seams(mesh, conn, cr.is_cut, avoid, o.seams);
      cr.seams_honoured = static_cast<int>(o.seams.size() - cr.seams_refused.size());
    }
    std::unique_ptr<Connectivity> disk_conn;  // cr.disk's, for its first circle map
    cr.disk = slice_along(mesh, conn, cr.is_cut, &disk_conn);

    const bool augment = o.augment < 0 ? (b == 0 || g > 0 || b > 1) : o.augment > 0;
    auto cut_vertices = [&](const std::vector<char>& is_cut) {
      std::vector<char> on_cut(mesh.n_vertices(), 0);
      for (int e = 0; e < conn.n_edges(); ++e)
        if (is_cut[e]) on_cut[conn.from(conn.edge_halfedge(e))] = on_cut[conn.to(conn.edge_halfedge(e))] = 1;
      return on_cut;
    };
    if (augment && o.coarse_above >= 0 && mesh.n_faces() > o.coarse_above && o.seams.empty() && o.avoid_edges.empty() && o.max_augment > 0) {
      if (!coarse_plan) coarse_plan = plan_on_coarse_copy();
      if (coarse_plan->faces > 0) {
        // The coarse copy's paths, in its order, each from its start to this cut as it grows.
        std::vector<char> is_cut = cr.is_cut;
        std::vector<char> on_cut = cut_vertices(is_cut);
        std::vector<int> starts;
        for (int start : coarse_plan->starts) {
          if (on_cut[start]) continue;
          const std::vector<int> path = path_to_cut(start, on_cut);
          if (path.empty()) continue;
          for (int e : path) {
            is_cut[e] = 1;
            on_cut[conn.from(conn.edge_halfedge(e))] = on_cut[conn.to(conn.edge_halfedge(e))] = 1;
          }
          starts.push_back(start);
        }
        Disk d2;
        bool sliced = true;
        try {
          d2 = slice_along(mesh, conn, is_cut);
        } catch (const InvalidInput&) {
          sliced = false;  // not one disk (cannot happen for paths to a connected cut): full-size trials
        }
        if (sliced) {
          cr.is_cut = std::move(is_cut);
          cr.disk = std::move(d2);
          cr.augment_starts = std::move(starts);
          cr.augment_iterations = static_cast<int>(cr.augment_starts.size());
          cr.augment_coarse_faces = coarse_plan->faces;
          cr.augment_l2 = coarse_plan->l2;  // the copy's circle L2 (no circle map at full size)
          if (keep) keep->reset();
          if (o.on_augment) o.on_augment(cr.augment_iterations, cr.augment_l2.empty() ? 0.0 : cr.augment_l2.back());
          return final_l2;  // NaN: a candidate's circle L2 is measured by circle_proxy when needed
        }
      }
    }
    if (augment) {
      // Augmentation loop on the circle (ALGORITHMS.md 3.5): cut to the worst-stretch vertex by
      // the shortest path through uncut vertices; keep it while the circle L2 stretch drops.
      Eigen::MatrixX2d uv;
      double S0 = 0;  // the current cut's first-solve L2
      // cr.disk_order: the accepted disk's elimination order (input vertex ids), each trial's start.
      double S = circle_l2(cr.disk, std::move(disk_conn), &uv, &S0, std::numeric_limits<double>::infinity(), keep, true, nullptr,
                           &cr.disk_order);
      final_l2 = S;
      cr.augment_l2.push_back(S);
      for (int step = 0; step < o.max_augment; ++step) {
        if (o.on_progress) o.on_progress("cut", std::min(0.99, 0.1 + 0.9 * step / std::max(1, o.max_augment)));
        const std::vector<char> on_cut = cut_vertices(cr.is_cut);
        // Without a usable map (blind), the path starts at the vertex farthest from the cut and
        // is kept whatever the next map gives, until a map is usable (at most max_augment steps).
        const bool blind = !std::isfinite(S);
        int start = -1;
        if (blind) {
          start = farthest_from_cut(on_cut);
        } else {
          // The first wedge off the cut of largest stretch (NaN never wins).
          const Eigen::VectorXd sigma = vertex_stretch(cr.disk.mesh, uv);
          int worst = -1;
          for (int w = 0; w < cr.disk.mesh.n_vertices(); ++w)
            if (!on_cut[cr.disk.wedge_vertex[w]] && (worst < 0 || sigma(w) > sigma(worst) || std::isnan(sigma(worst)))) worst = w;
          if (worst >= 0) start = cr.disk.wedge_vertex[worst];
        }
        if (start < 0) break;
        const std::vector<int> path = path_to_cut(start, on_cut);
        if (path.empty()) break;
        std::vector<char> trial = cr.is_cut;
        for (int e : path) trial[e] = 1;
        Disk d2;
        std::unique_ptr<Connectivity> d2_conn;
        try {
          d2 = slice_along(mesh, conn, trial, &d2_conn);
        } catch (const InvalidInput&) {
          break;
        }
        Eigen::MatrixX2d uv2;
        double S20 = 0;
        std::vector<int> order2;
        std::shared_ptr<PreparedConvexMap> trial_keep;  // its analysis, for the square map if accepted
        const double S2 = circle_l2(d2, std::move(d2_conn), &uv2, &S20, S0 * (1 + o.screen_margin), keep ? &trial_keep : nullptr,
                                    false, cr.disk_order.empty() ? nullptr : &cr.disk_order, &order2);
        if (std::isinf(S2) && !blind) ++cr.screened_trials;
        if (!blind && !(S2 < S * (1 - 1e-4))) break;
        S0 = S20;
        cr.is_cut = std::move(trial);
        cr.augment_starts.push_back(start);
        cr.disk = std::move(d2);
        cr.disk_order = std::move(order2);
        if (keep) *keep = std::move(trial_keep);  // the old one was the old disk's
        uv = std::move(uv2);
        S = S2;
        final_l2 = S;
        cr.augment_l2.push_back(S);
        ++cr.augment_iterations;
        if (o.on_augment) o.on_augment(cr.augment_iterations, S);
      }
    }
    return final_l2;
  };
  // Auto: the candidate that loses on its circle map; the square map decides (detail::parameterize).
  std::optional<CutResult> alternative;
  const bool loops_only = have_loops && o.initial == InitialCut::Loops;
  const double peel_l2 = loops_only ? 0.0 : finish(r, keep_solver);
  if (have_loops) {
    // Auto keeps the candidate whose circle map stretches less after its augmentation (a shorter
    // cut alone is not enough: on fertility the loops are 6 % shorter but their 8 loops through one
    // base point crowd it, L2 1.80 -> 4.69); Loops keeps the loops.
    std::shared_ptr<PreparedConvexMap> keep_loops;
    double loops_l2 = std::numeric_limits<double>::infinity();
    try {
      loops_l2 = finish(loops, keep_solver ? &keep_loops : nullptr);
    } catch (const InvalidInput&) {  // a job's cancel (thrown by on_progress) goes through
      if (loops_only) throw;  // Auto keeps the peeling's cut when the loops' one cannot be used
    } catch (const SolverFailure&) {
      if (loops_only) throw;
    }
    const double a = loops_only ? 0.0 : std::isnan(peel_l2) ? circle_proxy(r.is_cut) : peel_l2;
    const double l = std::isnan(loops_l2) ? circle_proxy(loops.is_cut) : loops_l2;
    if (loops_only || l < a) {
      if (!loops_only) alternative = std::move(r);
      r = std::move(loops);
      if (keep_solver) *keep_solver = std::move(keep_loops);
    } else if (std::isfinite(l)) {
      alternative = std::move(loops);
    }
  } else if (o.initial == InitialCut::Loops && b == 0 && g > 0) {
    r.initial = InitialCut::Loops;  // the loops gave the peeling's own cut
  }

  figures(mesh, conn, avoid, r);
  if (alternative) {
    figures(mesh, conn, avoid, *alternative);
    r.alternatives.push_back(std::move(*alternative));
  }
  return r;
}

namespace {
// Figures of a cut: cut edges, cut % (boundary edges excluded), nodes and paths.
void figures(const TriMesh& mesh, const Connectivity& conn, const std::vector<char>& avoid, CutResult& r) {
  double cut_len = 0;
  const double total = total_edge_length(mesh, conn);
  std::vector<int> deg(mesh.n_vertices(), 0);
  for (int e = 0; e < conn.n_edges(); ++e) {
    if (!r.is_cut[e]) continue;
    ++deg[conn.from(conn.edge_halfedge(e))], ++deg[conn.to(conn.edge_halfedge(e))];
    if (conn.is_boundary_edge(e)) continue;
    ++r.cut_edges;
    r.avoided_cut += avoid[e];
    cut_len += edge_length(mesh, conn, e);
  }
  r.cut_percent = total > 0 ? 100 * cut_len / total : 0;
  for (int v = 0; v < mesh.n_vertices(); ++v) r.cut_nodes += deg[v] > 0 && deg[v] != 2;
  for (int w : r.disk.loop) r.cut_paths += deg[r.disk.wedge_vertex[w]] != 2;
}
}  // namespace

}  // namespace uvbrush
