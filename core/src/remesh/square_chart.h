#pragma once

// Internal: the seam structure of a square chart recovered from its UVs alone (ALGORITHMS.md 7.3
// step 1 and 11.1), shared by the geometry-image sampler and the re-quantization.

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/uv_map.h"

#include <vector>

namespace uvbrush::detail {

struct SquareChart {
  std::vector<int> loop;        ///< boundary wedges, counter-clockwise
  std::vector<int> vertex_of;   ///< mesh vertex of each wedge (-1: unreferenced)
  std::vector<int> mate;        ///< loop edge p (loop[p] -> loop[p+1]) -> its mate loop edge, -1 if unmated
  /// Perimeter coordinate of each loop position in side units, counter-clockwise from (0, 0),
  /// unwrapped to increase along the loop; m + 1 entries, T[m] = T[0] + 4.
  std::vector<double> T;
  /// Loop positions that are nodes: seam degree != 2, on a corner, or the mate copy of a node.
  std::vector<char> is_node;
  int n_wedges = 0;
  int m() const { return static_cast<int>(loop.size()); }
};

/// Reads the chart of `uv` on `mesh`. Throws InvalidInput (prefixed by `where`) when it is not one
/// disk with every boundary UV on the unit square's perimeter, running once around it.
SquareChart read_square_chart(const TriMesh& mesh, const UvMap& uv, const char* where);

/// Perimeter coordinate in [0, 4) of a UV on the unit square's boundary.
double perimeter_coordinate(double u, double v);
/// The UV of perimeter coordinate t (any real; taken modulo 4).
Eigen::Vector2d perimeter_point(double t);

}  // namespace uvbrush::detail
