#pragma once

#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/uv_map.h"

namespace uvbrush {

/// Per-face Jacobian data of a UV map (Sander et al. 2001), each #F.
struct FaceStretch {
  Eigen::VectorXd area_3d;    ///< A3(f) > 0
  Eigen::VectorXd area_uv;    ///< signed A2(f)
  Eigen::VectorXd sigma_max;  ///< Gamma: largest singular value of d(xyz)/d(uv)
  Eigen::VectorXd sigma_min;  ///< gamma: smallest singular value
  Eigen::VectorXd l2;         ///< sqrt((Gamma^2 + gamma^2) / 2), unnormalised
};

/// Computes FaceStretch; faces with A2 == 0 get +inf stretch. Shapes must match.
FaceStretch face_stretch(const TriMesh& mesh, const UvMap& uv);

/// The report on any UV map (see README "Metrics"). A face is degenerate when
/// |A2| <= 1e-14 * max |A2|; flipped when its A2 has the sign opposite to the majority.
/// Flipped faces enter through |A2|; degenerate faces are left out of the sums and counted.
struct UvMetrics {
  int faces = 0;
  double l2_stretch = 0;       ///< normalised L2 stretch, 1 = isometric up to scale
  double linf_stretch = 0;     ///< normalised max Gamma
  int flipped = 0;
  int degenerate_uv = 0;
  double edge_distortion = 0;  ///< seed thesis Table 4.2, in [0, 2]
  double angle_distortion = 0; ///< mean |theta3 - theta2| over corners, radians
  double area_distortion = 0;  ///< in [0, 2]
  double mips = 0;             ///< area-weighted mean of (Gamma/gamma + gamma/Gamma)/2; 1 = conformal
};

/// Throws InvalidInput when uv.F_uv and mesh.F disagree in size or index out of range.
UvMetrics uv_metrics(const TriMesh& mesh, const UvMap& uv);

/// Normalised L2 stretch of a map that is known to be valid (all A2 > 0); +inf otherwise.
/// Cheap form used inside the optimisers.
double l2_stretch(const TriMesh& mesh, const UvMap& uv);

}  // namespace uvbrush
