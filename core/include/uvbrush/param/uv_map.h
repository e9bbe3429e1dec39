#pragma once

#include <Eigen/Core>

namespace uvbrush {

/// A UV map on corners, as OBJ's `vt`: #UV by 2 coordinates and #F by 3 indices into them,
/// face-parallel to the mesh's F. Seams are vertices whose corners use several UV indices.
struct UvMap {
  Eigen::MatrixX2d uv;
  Eigen::MatrixX3i F_uv;
};

}  // namespace uvbrush
