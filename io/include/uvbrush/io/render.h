#pragma once

#include "uvbrush/assist/regions.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/uv_map.h"

#include <vector>

namespace uvbrush::io {

/// A small headless software rasteriser for the report's pictures (z-buffer, orthographic view,
/// head light, anti-aliasing-free), so no GPU or display is needed.

/// Per-face colours by region: R_a green, R_f yellow, others light grey (the thesis's Fig. 3.1).
Eigen::MatrixX3i region_colors(const std::vector<Region>& labels);
/// Per-face colours by normalised L2 stretch: white at 1, red for under-sampled (>= 4), blue for
/// over-sampled (<= 1/2), on a log scale.
Eigen::MatrixX3i stretch_colors(const TriMesh& mesh, const UvMap& uv);

/// The UV layout in the unit square (v up), faces filled with `face_rgb`, edges drawn.
Image render_uv_layout(const UvMap& uv, const Eigen::MatrixX3i& face_rgb, int size = 800, bool edges = true);

/// What render_mesh() paints on the surface.
struct SurfaceStyle {
  const UvMap* checker_uv = nullptr;          ///< checkerboard through these UVs
  int checks = 16;                            ///< squares per unit of UV
  const Eigen::MatrixX3i* face_rgb = nullptr; ///< or flat face colours (else light grey)
  bool wireframe = false;                     ///< draw the visible edges
};
/// The mesh seen along `view_dir` (orthographic, fitted to the image), lit by a head light.
Image render_mesh(const TriMesh& mesh, const SurfaceStyle& style, int width = 800, int height = 800,
                  const Eigen::Vector3d& view_dir = Eigen::Vector3d(-0.55, -0.45, -0.7));

/// `a` and `b` next to each other (same height assumed), with a gap.
Image side_by_side(const Image& a, const Image& b, int gap = 8);

}  // namespace uvbrush::io
