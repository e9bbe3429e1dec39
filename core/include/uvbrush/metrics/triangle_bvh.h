#pragma once

#include <Eigen/Core>
#include <vector>

#include "uvbrush/mesh/tri_mesh.h"

namespace uvbrush {

/// Exact closest-point queries on the triangles of a mesh: a bounding-volume hierarchy (median
/// split on the longest axis, up to 4 triangles a leaf) walked nearest box first, with a hint
/// (the triangle closest to the previous, nearby query) as the first bound. The hierarchy of
/// Metro-style sampling, where one query follows another a few samples apart. Built in
/// parallel; the tree and every answer are the same for any thread count. Degenerate triangles
/// (zero area) are left out.
class TriangleBvh {
 public:
  explicit TriangleBvh(const TriMesh& mesh);

  struct Hit {
    double squared_distance = 0;
    int triangle = -1;      ///< index into the mesh's faces
    Eigen::Vector3d point;  ///< the closest point
  };
  /// The closest point of the surface to `p`. `hint` (a face of the mesh, or -1) only makes the
  /// walk shorter; the distance found does not depend on it.
  Hit closest(const Eigen::Vector3d& p, int hint = -1) const;
  /// Squared distances of `n` points that lie close together (consecutive Metro samples) in one
  /// walk: the first point's closest triangle bounds every point's distance, one walk gathers the
  /// leaves that can beat that bound for any point of the batch, and each point only tests
  /// those (a point-box test each, then their triangles). Exact: the same distances as
  /// closest(). `hint` as in closest(); on return, the closest triangle of the last point.
  void squared_distances(const Eigen::Vector3d* points, int n, double* d2, int& hint) const;
  int n_triangles() const { return static_cast<int>(tri_.size()); }

 private:
  struct Tri {
    Eigen::Vector3d a, b, c;
    int face;
  };
  struct Node {
    Eigen::Vector3d lo, hi;
    int first;  ///< leaf: first triangle; inner: the second child (the first is the next node)
    int count;  ///< triangles in a leaf, 0 for an inner node
  };
  static int subtree_nodes(int k);
  void build(int node, int begin, int end, std::vector<int>& order, const std::vector<Eigen::Vector3d>& centroid);
  std::vector<Tri> tri_;
  std::vector<int> slot_of_face_;  ///< face -> position in tri_, -1 when left out
  std::vector<Node> nodes_;
};

/// The point of triangle (a, b, c) closest to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c);

}  // namespace uvbrush
