#include "uvbrush/metrics/triangle_bvh.h"

#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <limits>
#include <numeric>

#include "uvbrush/errors.h"

namespace uvbrush {

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

namespace {
constexpr int kLeafSize = 4;
constexpr int kParallelSplit = 1 << 14;  // subtrees above this many triangles are built as tasks

double box_squared_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0.0).squaredNorm();
}
}  // namespace

TriangleBvh::TriangleBvh(const TriMesh& m) {
  slot_of_face_.assign(static_cast<size_t>(m.n_faces()), -1);
  for (int f = 0; f < m.n_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    if ((b - a).cross(c - a).squaredNorm() > 0) tri_.push_back({a, b, c, f});
  }
  if (tri_.empty()) throw InvalidInput("closest point: the mesh has no non-degenerate triangle");
  const int n = static_cast<int>(tri_.size());
  std::vector<Eigen::Vector3d> centroid(tri_.size());
  for (size_t i = 0; i < tri_.size(); ++i) centroid[i] = (tri_[i].a + tri_[i].b + tri_[i].c) / 3;
  std::vector<int> order(tri_.size());
  std::iota(order.begin(), order.end(), 0);
  nodes_.resize(static_cast<size_t>(subtree_nodes(n)));
  build(0, 0, n, order, centroid);
  std::vector<Tri> sorted(tri_.size());
  for (size_t i = 0; i < tri_.size(); ++i) sorted[i] = tri_[static_cast<size_t>(order[i])];
  tri_ = std::move(sorted);
  for (size_t i = 0; i < tri_.size(); ++i) slot_of_face_[static_cast<size_t>(tri_[i].face)] = static_cast<int>(i);
}

// Nodes of the subtree of k triangles: it depends on k only, so each child's node range is known
// before it is built and parallel builds never share a counter.
int TriangleBvh::subtree_nodes(int k) { return k <= kLeafSize ? 1 : 1 + subtree_nodes(k / 2) + subtree_nodes(k - k / 2); }

// Builds the subtree of order[begin, end) at `node`, its nodes numbered depth first from `node`.
void TriangleBvh::build(int node, int begin, int end, std::vector<int>& order, const std::vector<Eigen::Vector3d>& centroid) {
  Node& n = nodes_[static_cast<size_t>(node)];
  n.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  n.hi = -n.lo;
  Eigen::Vector3d clo = n.lo, chi = n.hi;
  for (int i = begin; i < end; ++i) {
    const int k = order[static_cast<size_t>(i)];
    const Tri& t = tri_[static_cast<size_t>(k)];
    n.lo = n.lo.cwiseMin(t.a).cwiseMin(t.b).cwiseMin(t.c);
    n.hi = n.hi.cwiseMax(t.a).cwiseMax(t.b).cwiseMax(t.c);
    clo = clo.cwiseMin(centroid[static_cast<size_t>(k)]);
    chi = chi.cwiseMax(centroid[static_cast<size_t>(k)]);
  }
  const int count = end - begin;
  if (count <= kLeafSize) {
    n.first = begin, n.count = count;
    return;
  }
  int axis = 0;
  (chi - clo).maxCoeff(&axis);
  const int mid = begin + count / 2;
  std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end, [&](int x, int y) {
    const double cx = centroid[static_cast<size_t>(x)](axis), cy = centroid[static_cast<size_t>(y)](axis);
    return cx < cy || (cx == cy && x < y);  // a strict total order: the same tree every time
  });
  const int left = node + 1, right = left + subtree_nodes(mid - begin);
  n.first = right, n.count = 0;
  if (count > kParallelSplit) {
    tbb::task_group g;
    g.run([&] { build(left, begin, mid, order, centroid); });
    build(right, mid, end, order, centroid);
    g.wait();
  } else {
    build(left, begin, mid, order, centroid);
    build(right, mid, end, order, centroid);
  }
}

TriangleBvh::Hit TriangleBvh::closest(const Eigen::Vector3d& p, int hint) const {
  Hit best;
  best.squared_distance = std::numeric_limits<double>::infinity();
  auto test = [&](int slot) {
    const Tri& t = tri_[static_cast<size_t>(slot)];
    const Eigen::Vector3d q = closest_point_on_triangle(p, t.a, t.b, t.c);
    const double d2 = (q - p).squaredNorm();
    // Ties go to the lower face id, so the answer does not depend on the visiting order.
    if (d2 < best.squared_distance || (d2 == best.squared_distance && t.face < best.triangle))
      best.squared_distance = d2, best.triangle = t.face, best.point = q;
  };
  if (hint >= 0 && hint < static_cast<int>(slot_of_face_.size()) && slot_of_face_[static_cast<size_t>(hint)] >= 0)
    test(slot_of_face_[static_cast<size_t>(hint)]);
  struct Entry {
    int node;
    double d2;
  };
  Entry stack[128];  // depth <= log2(#triangles) + 1
  int top = 0;
  stack[top++] = {0, 0.0};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 > best.squared_distance) continue;  // the bound shrank since it was pushed
    const Node& n = nodes_[static_cast<size_t>(e.node)];
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) test(i);
      continue;
    }
    const int a = e.node + 1, b = n.first;
    const Node& na = nodes_[static_cast<size_t>(a)];
    const Node& nb = nodes_[static_cast<size_t>(b)];
    const double da = box_squared_distance(p, na.lo, na.hi), db = box_squared_distance(p, nb.lo, nb.hi);
    // Push the farther child first so the nearer one is walked first; <= keeps tied faces.
    if (da <= db) {
      if (db <= best.squared_distance) stack[top++] = {b, db};
      if (da <= best.squared_distance) stack[top++] = {a, da};
    } else {
      if (da <= best.squared_distance) stack[top++] = {a, da};
      if (db <= best.squared_distance) stack[top++] = {b, db};
    }
  }
  return best;
}

void TriangleBvh::squared_distances(const Eigen::Vector3d* points, int n, double* d2, int& hint) const {
  if (n <= 0) return;
  const Hit first = closest(points[0], hint);
  d2[0] = first.squared_distance;
  hint = first.triangle;
  if (n == 1) return;
  // Upper bounds: the distance of each point to the first point's triangle.
  const Tri& t0 = tri_[static_cast<size_t>(slot_of_face_[static_cast<size_t>(first.triangle)])];
  Eigen::Vector3d lo = points[0], hi = points[0];
  double bound = 0;
  for (int i = 1; i < n; ++i) {
    d2[i] = (closest_point_on_triangle(points[i], t0.a, t0.b, t0.c) - points[i]).squaredNorm();
    bound = std::max(bound, d2[i]);
    lo = lo.cwiseMin(points[i]), hi = hi.cwiseMax(points[i]);
  }
  // Leaves whose box comes within sqrt(bound) of the batch's box: the only ones that can hold a
  // closer triangle for some point of the batch.
  constexpr int kMaxLeaves = 96;
  int leaves[kMaxLeaves];
  int n_leaves = 0;
  bool overflow = false;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0 && !overflow) {
    const Node& node = nodes_[static_cast<size_t>(stack[--top])];
    const double gap = (node.lo - hi).cwiseMax(lo - node.hi).cwiseMax(0.0).squaredNorm();
    if (gap > bound) continue;
    if (node.count > 0) {
      if (n_leaves == kMaxLeaves) overflow = true;
      else leaves[n_leaves++] = static_cast<int>(&node - nodes_.data());
      continue;
    }
    stack[top++] = node.first;
    stack[top++] = static_cast<int>(&node - nodes_.data()) + 1;
  }
  int last = first.triangle;
  for (int i = 1; i < n; ++i) {
    if (overflow) {  // a spread-out batch: one walk per point
      const Hit h = closest(points[i], last);
      d2[i] = h.squared_distance;
      last = h.triangle;
      continue;
    }
    double best = d2[i];
    if (last != first.triangle) {  // the previous point's triangle: usually this one's too
      const Tri& t = tri_[static_cast<size_t>(slot_of_face_[static_cast<size_t>(last)])];
      best = std::min(best, (closest_point_on_triangle(points[i], t.a, t.b, t.c) - points[i]).squaredNorm());
    }
    for (int k = 0; k < n_leaves; ++k) {
      const Node& leaf = nodes_[static_cast<size_t>(leaves[k])];
      if (box_squared_distance(points[i], leaf.lo, leaf.hi) > best) continue;
      for (int j = leaf.first; j < leaf.first + leaf.count; ++j) {
        const Tri& t = tri_[static_cast<size_t>(j)];
        const double dj = (closest_point_on_triangle(points[i], t.a, t.b, t.c) - points[i]).squaredNorm();
        if (dj < best) best = dj, last = t.face;
      }
    }
    d2[i] = best;
  }
  hint = last;
}

}  // namespace uvbrush
