#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace uvbrush {

/// A triangle mesh: #V by 3 positions and #F by 3 vertex indices, counter-clockwise faces.
struct TriMesh {
  Eigen::MatrixX3d V;  ///< vertex positions
  Eigen::MatrixX3i F;  ///< faces, 0-based vertex indices

  int n_vertices() const { return static_cast<int>(V.rows()); }
  int n_faces() const { return static_cast<int>(F.rows()); }
};

}  // namespace uvbrush
