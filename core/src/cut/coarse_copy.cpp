// A coarse copy of a mesh by rounds of independent shortest-edge collapses (the cut decides its
// augmentation on it: cut/cut_internal.h). Each kept vertex is one of the input's, at its own
// position, so a coarse vertex names a vertex of the input.
#include "cut/cut_internal.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "uvbrush/mesh/connectivity.h"

namespace uvbrush::detail {
namespace {

// One round: collapses short edges b -> a whose one-rings do not touch another collapse of the
// round (so each test sees the mesh as it is), keeping the topology (two common neighbours, both
// ends of valence > 3, neither on a boundary) and every moved triangle's orientation. Returns
// the number of collapses; `m` and `keep` are compacted.
int collapse_round(TriMesh& m, std::vector<int>& keep, int budget) {
  const Connectivity c(m.F, m.n_vertices());
  const int nv = m.n_vertices();
  // Edges by length, shortest first (float keys: the order only needs to be roughly right).
  std::vector<std::pair<float, int>> order(static_cast<size_t>(c.n_edges()));
  for (int e = 0; e < c.n_edges(); ++e) {
    const int h = c.edge_halfedge(e);
    order[static_cast<size_t>(e)] = {static_cast<float>((m.V.row(c.to(h)) - m.V.row(c.from(h))).squaredNorm()), e};
  }
  std::sort(order.begin(), order.end());
  std::vector<char> busy(static_cast<size_t>(nv), 0);
  std::vector<int> into(static_cast<size_t>(nv));
  std::iota(into.begin(), into.end(), 0);
  std::vector<int> stamp(static_cast<size_t>(nv), -1);
  // The one-ring of an interior vertex, counter-clockwise from its outgoing half-edge.
  auto ring = [&c](int v, auto&& visit) {
    for (int h = c.out_halfedge(v);;) {
      visit(h);
      h = c.next_ccw(h);
      if (h == c.out_halfedge(v)) break;
    }
  };
  int done = 0;
  for (const auto& item : order) {
    const int e = item.second;
    if (done >= budget) break;
    const int h = c.edge_halfedge(e);
    int a = c.from(h), b = c.to(h);
    if (busy[static_cast<size_t>(a)] || busy[static_cast<size_t>(b)] || c.is_boundary_vertex(a) || c.is_boundary_vertex(b)) continue;
    if (c.valence(a) <= 3 || c.valence(b) <= 3 || c.valence(a) + c.valence(b) > 16) continue;
    int common = 0;
    ring(a, [&](int x) { stamp[static_cast<size_t>(c.to(x))] = e; });
    ring(b, [&](int x) { common += stamp[static_cast<size_t>(c.to(x))] == e; });
    if (common != 2) continue;
    // b moves onto a: every face of b's fan without a keeps its orientation (with a margin).
    auto fan_ok = [&](int from, int onto) {
      bool ok = true;
      ring(from, [&](int hb) {
        if (!ok) return;
        const int f = Connectivity::face(hb);
        int j = -1;
        for (int k = 0; k < 3; ++k)
          if (m.F(f, k) == onto) j = k;
        if (j >= 0) return;
        Eigen::Vector3d p[3];
        for (int k = 0; k < 3; ++k) p[k] = m.V.row(m.F(f, k));
        const Eigen::Vector3d before = (p[1] - p[0]).cross(p[2] - p[0]);
        for (int k = 0; k < 3; ++k)
          if (m.F(f, k) == from) p[k] = m.V.row(onto);
        const Eigen::Vector3d after = (p[1] - p[0]).cross(p[2] - p[0]);
        if (!(before.dot(after) > 0.25 * before.norm() * after.norm())) ok = false;
        // No slivers: the shape quality 2 sqrt(3) |n| / sum of squared edges (1 = equilateral)
        // stays above 0.2, or does not drop where it already was below.
        const double q = 2 * std::sqrt(3.0) * after.norm() /
                         ((p[1] - p[0]).squaredNorm() + (p[2] - p[1]).squaredNorm() + (p[0] - p[2]).squaredNorm());
        if (q < 0.2) {
          Eigen::Vector3d o[3];
          for (int k = 0; k < 3; ++k) o[k] = m.V.row(m.F(f, k));
          const double q0 = 2 * std::sqrt(3.0) * before.norm() /
                            ((o[1] - o[0]).squaredNorm() + (o[2] - o[1]).squaredNorm() + (o[0] - o[2]).squaredNorm());
          if (q < q0) ok = false;
        }
      });
      return ok;
    };
    if (!fan_ok(b, a)) {
      if (!fan_ok(a, b)) continue;
      std::swap(a, b);
    }
    into[static_cast<size_t>(b)] = a;
    busy[static_cast<size_t>(a)] = busy[static_cast<size_t>(b)] = 1;
    ring(a, [&](int x) { busy[static_cast<size_t>(c.to(x))] = 1; });
    ring(b, [&](int x) { busy[static_cast<size_t>(c.to(x))] = 1; });
    ++done;
  }
  if (done == 0) return 0;
  std::vector<int> index(static_cast<size_t>(nv), -1);
  std::vector<int> kept;
  for (int v = 0; v < nv; ++v)
    if (into[static_cast<size_t>(v)] == v) index[static_cast<size_t>(v)] = static_cast<int>(kept.size()), kept.push_back(v);
  Eigen::MatrixX3i F(m.n_faces(), 3);
  int nf = 0;
  for (int f = 0; f < m.n_faces(); ++f) {
    const int x = into[static_cast<size_t>(m.F(f, 0))], y = into[static_cast<size_t>(m.F(f, 1))], z = into[static_cast<size_t>(m.F(f, 2))];
    if (x == y || y == z || z == x) continue;  // the two faces on a collapsed edge
    F.row(nf++) << index[static_cast<size_t>(x)], index[static_cast<size_t>(y)], index[static_cast<size_t>(z)];
  }
  Eigen::MatrixX3d V(static_cast<Eigen::Index>(kept.size()), 3);
  std::vector<int> keep2(kept.size());
  for (size_t i = 0; i < kept.size(); ++i) {
    V.row(static_cast<Eigen::Index>(i)) = m.V.row(kept[i]);
    keep2[i] = keep[static_cast<size_t>(kept[i])];
  }
  m.V = std::move(V);
  m.F = F.topRows(nf);
  keep = std::move(keep2);
  return done;
}

}  // namespace

CoarseCopy coarse_copy(const TriMesh& mesh, int target_faces) {
  CoarseCopy r;
  r.mesh = mesh;
  r.fine_vertex.resize(static_cast<size_t>(mesh.n_vertices()));
  std::iota(r.fine_vertex.begin(), r.fine_vertex.end(), 0);
  while (r.mesh.n_faces() > target_faces) {
    const int before = r.mesh.n_faces();
    // Two faces go per collapse: stop at the target rather than below it.
    const int collapsed = collapse_round(r.mesh, r.fine_vertex, (before - target_faces + 1) / 2);
    if (collapsed == 0 || collapsed * 100 < before / 2) break;  // < 1 % of the faces went
  }
  return r;
}

}  // namespace uvbrush::detail
