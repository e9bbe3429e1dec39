#pragma once

#include <Eigen/Core>

#include <vector>

namespace uvbrush {

/// Settings of the atlas packing of a mesh with several parts (one chart each).
struct PackOptions {
  int texture_size = 1024;    ///< texels per side of the texture the gutter is measured in; [16, 65536]
  double gutter_texels = 2;   ///< texels between two charts (half of it at the texture's border); [0, 64]
};

/// One chart to place: its UV bounding box and its share of the texture.
struct ChartToPack {
  Eigen::Vector2d lo, hi;     ///< UV bounding box as mapped
  double area_3d = 0;         ///< surface area of the part
  double area_uv = 0;         ///< UV area of the chart as mapped (> 0)
};

/// Where each chart goes: uv' = offset + scale * (uv - lo). Every chart gets the same texel
/// density (UV-area share / 3D-area share, equal for all), so its UV area is proportional to its
/// 3D area share.
struct PackResult {
  std::vector<Eigen::Vector2d> offset;
  std::vector<double> scale;
  double efficiency = 0;      ///< UV area of the charts / unit square area, in (0, 1]
  int shelves = 0;            ///< rows of the shelf packing
};

/// Shelf packing of the charts' boxes (tallest first, left to right, rows bottom to top) into
/// [0, 1]^2 with `gutter_texels` / `texture_size` between boxes; the common density is the
/// largest that fits (bisection on it). Throws InvalidInput on an empty list or a chart without
/// area.
PackResult pack_charts(const std::vector<ChartToPack>& charts, const PackOptions& options = {});

}  // namespace uvbrush
