#pragma once

#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/uv_map.h"
#include "uvbrush/solver/sparse_lu.h"

#include <array>
#include <vector>

namespace uvbrush {

/// Geometry-image sizes n accepted anywhere (n x n samples).
inline constexpr int kMinGrid = 2;
inline constexpr int kMaxGrid = 8193;
/// The seed thesis's remesh sizes M1..M4 (Table 4.4: 968, 1922, 3872, 7938 faces).
inline constexpr std::array<int, 4> kThesisGrids = {23, 32, 45, 64};

/// How a square map serves a remesh of size n.
enum class GridFit {
  Exact,       ///< every cut-node already sits on the n-grid: sampled as it is
  Requantize,  ///< the boundary is re-quantised for n first (ALGORITHMS.md 7.3)
  TooCoarse    ///< a side has more cut-paths than n - 1 grid intervals
};
const char* to_string(GridFit f);

/// The remesh sizes a square map supports. This is the one place where the rule "n - 1 a multiple
/// of the boundary quantum" is written; every front end asks it instead of computing it.
struct GridSupport {
  /// Smallest G such that every cut-node lies on a multiple of 1/G (a map from uvbrush's square
  /// parameterization built for n has a divisor of n - 1); 0 when none up to kMaxGrid - 1.
  int quantum = 0;
  /// Smallest n re-quantization can reach: n - 1 >= the cut-paths on the busiest side.
  int min_grid = kMinGrid;
  int max_grid = kMaxGrid;
  /// Throws InvalidInput when n is outside [kMinGrid, kMaxGrid].
  GridFit fit(int n) const;
  /// Sizes to offer in a picker: the thesis's M1..M4 (23, 32, 45, 64), powers of two plus one up
  /// to `up_to`, and the exact multiples of the quantum among them; sorted, all >= min_grid.
  std::vector<int> suggested(int up_to = 1025) const;
};

/// GridSupport of a square map (one disk chart, every boundary UV on the unit square's perimeter).
/// Throws InvalidInput otherwise.
GridSupport grid_support(const TriMesh& mesh, const UvMap& uv);

/// A square map re-quantised for another geometry-image size.
struct RequantizeResult {
  UvMap uv;                        ///< same F_uv as the input map
  int grid_intervals = 0;          ///< G' = n - 1 the boundary now fits
  bool changed = false;            ///< false: the map already fitted and is returned unchanged
  double max_uv_displacement = 0;  ///< largest UV move of a wedge (0 when unchanged)
  int moved_nodes = 0;             ///< cut-nodes that were off the new grid
};

/// Re-quantises the boundary of a square map for an n x n geometry image (ALGORITHMS.md 7.3): new
/// integer path lengths (mates equal, each side exactly n - 1 intervals), boundary wedges moved
/// keeping their relative place inside their path (mates stay mirrored), the interior re-embedded
/// with 2D mean value weights of the current UV triangulation, so an unchanged boundary is the
/// identity and the map stays flip-free. Returns the map unchanged when it already fits n.
/// Throws InvalidInput when the map is not a square chart or n is too coarse for its cut, and
/// SolverFailure if the re-embedding flips a triangle.
RequantizeResult requantize_square_map(const TriMesh& mesh, const UvMap& uv, int n, LuBackend backend = LuBackend::Auto);

}  // namespace uvbrush
