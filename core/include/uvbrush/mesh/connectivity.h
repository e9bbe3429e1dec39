#pragma once

#include "uvbrush/mesh/tri_mesh.h"

#include <vector>

namespace uvbrush {

/// Half-edge connectivity of an edge-manifold, consistently oriented triangle mesh, built once
/// from F and immutable afterwards. Half-edge h = 3 f + k runs from F(f, k) to F(f, (k+1) % 3),
/// with its face on the left. Vertices without faces have no outgoing half-edge (-1).
///
/// Throws InvalidInput when an edge has more than two faces, when two faces traverse an edge in
/// the same direction (inconsistent orientation), or when a vertex's faces do not form a single
/// fan (bow-tie vertex).
class Connectivity {
 public:
  explicit Connectivity(const Eigen::MatrixX3i& F, int n_vertices);

  int n_vertices() const { return n_vertices_; }
  int n_faces() const { return static_cast<int>(to_.size() / 3); }
  int n_halfedges() const { return static_cast<int>(to_.size()); }
  int n_edges() const { return static_cast<int>(edge_halfedge_.size()); }

  static int face(int h) { return h / 3; }
  static int next(int h) { return h - h % 3 + (h % 3 + 1) % 3; }
  static int prev(int h) { return h - h % 3 + (h % 3 + 2) % 3; }
  int to(int h) const { return to_[h]; }
  int from(int h) const { return to_[prev(h)]; }
  /// The half-edge in the other direction, or -1 on the boundary.
  int opposite(int h) const { return opposite_[h]; }
  int edge(int h) const { return edge_of_[h]; }
  /// One half-edge of undirected edge e (the one with the smaller index).
  int edge_halfedge(int e) const { return edge_halfedge_[e]; }
  bool is_boundary_halfedge(int h) const { return opposite_[h] < 0; }
  bool is_boundary_edge(int e) const { return opposite_[edge_halfedge_[e]] < 0; }

  /// An outgoing half-edge of v; on the boundary, the one with no opposite, so that
  /// rotating counter-clockwise with next_ccw() visits the whole fan. -1 if isolated.
  int out_halfedge(int v) const { return out_[v]; }
  /// Next outgoing half-edge counter-clockwise around from(h), or -1 past the boundary.
  int next_ccw(int h) const { return opposite_[prev(h)]; }
  bool is_boundary_vertex(int v) const { return out_[v] >= 0 && opposite_[out_[v]] < 0; }
  /// Outgoing half-edges of v, counter-clockwise, starting at out_halfedge(v).
  std::vector<int> outgoing(int v) const;
  /// The same into `out` (cleared first; its capacity is reused: no allocation in a loop).
  void outgoing(int v, std::vector<int>& out) const {
    out.clear();
    for (int h = out_[v]; h >= 0;) {
      out.push_back(h);
      h = next_ccw(h);
      if (h == out_[v]) break;
    }
  }
  int valence(int v) const { return valence_[v]; }

  /// Boundary loops as vertex cycles; the interior lies to the left of each loop.
  const std::vector<std::vector<int>>& boundary_loops() const { return loops_; }
  int n_boundary_loops() const { return static_cast<int>(loops_.size()); }
  /// Per-face connected-component id (0-based) and their count.
  const std::vector<int>& face_component() const { return face_component_; }
  int n_components() const { return n_components_; }
  /// Vertices referenced by at least one face.
  int n_referenced_vertices() const { return n_referenced_; }
  /// Euler characteristic over referenced vertices: V - E + F.
  int euler_characteristic() const { return n_referenced_ - n_edges() + n_faces(); }
  /// One connected topological disk: one component, one boundary loop, Euler characteristic 1.
  /// The single test of "is this a disk" that every stage uses.
  bool is_disk() const { return n_components() == 1 && n_boundary_loops() == 1 && euler_characteristic() == 1; }
  /// Genus of a connected mesh, (2 - chi - b) / 2.
  int genus() const { return (2 - euler_characteristic() - n_boundary_loops()) / 2; }

 private:
  int n_vertices_ = 0;
  int n_components_ = 0;
  int n_referenced_ = 0;
  std::vector<int> to_, opposite_, edge_of_, edge_halfedge_, out_, valence_;
  std::vector<std::vector<int>> loops_;
  std::vector<int> face_component_;
};

}  // namespace uvbrush
