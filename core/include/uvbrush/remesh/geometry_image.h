#pragma once

#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/uv_map.h"

#include <vector>

namespace uvbrush {

/// An n x n geometry image (Gu, Gortler, Hoppe 2002) of a square chart: sample (i, j) at UV
/// (i/(n-1), j/(n-1)) holds a surface point, row-major as j * n + i.
struct GeometryImage {
  int n = 0;
  Eigen::MatrixX3d positions;  ///< n^2 by 3
  Eigen::MatrixX3d normals;    ///< n^2 by 3, unit (interpolated face normals of the input)
  int fallback_samples = 0;    ///< interior samples no triangle covered (fp noise), taken from the nearest
};

/// The remesh of a geometry image: the raw grid mesh and the one stitched along the cut.
struct RemeshResult {
  GeometryImage image;
  TriMesh raw;        ///< n^2 vertices, 2 (n-1)^2 faces (the thesis's counts, Table 4.4)
  TriMesh stitched;   ///< perimeter samples welded with their mates; degenerate faces dropped
  UvMap stitched_uv;  ///< per-corner grid UVs of `stitched` (i/(n-1), j/(n-1)); seams keep one per side
  int dropped_faces = 0;
  int tips = 0;       ///< degree-1 cut tips handled by the fixed diagonal rules
};

/// Samples `uv` (one square chart of `mesh`, every boundary UV on the perimeter, cut-nodes on
/// multiples of 1/G with G dividing n - 1, mates mirrored: what `uvbrush param` writes) on an
/// n x n grid and triangulates it, splitting each cell along its shorter 3D diagonal. Boundary
/// samples come from the boundary walk and are copied between mates, so the seams weld exactly.
/// Throws InvalidInput when the chart is not one square disk or a cut-node is off the n-grid
/// (requantize_square_map() first; Project::remesh() does that by itself).
RemeshResult remesh_geometry_image(const TriMesh& mesh, const UvMap& uv, int n);

}  // namespace uvbrush
