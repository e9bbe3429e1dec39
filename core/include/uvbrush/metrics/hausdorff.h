#pragma once

#include "uvbrush/mesh/tri_mesh.h"

#include <cstdint>
#include <functional>
#include <vector>

namespace uvbrush {

/// Settings of hausdorff().
struct HausdorffOptions {
  /// Area samples per direction; 0 = Metro's default 10 * max(#F_A, #F_B), capped at
  /// max_samples. Every vertex and about a tenth as many edge samples are measured on top.
  long samples = 0;
  /// The cap of the default count: 2^20 (the edge samples, a tenth of the count, shrink with it).
  /// Measured against Metro's full count (README "The sample budget"): the mean moves by 0.1 %,
  /// and with refine_faces the max is seed-independent and at or above the full count's, at a
  /// third of the time at 100k faces against a 513^2 remesh.
  long max_samples = 1L << 20;
  /// After the sampling, the faces of the largest sampled distances (this many per direction)
  /// are sampled again densely (refine_samples each), so that the max does not depend on the
  /// budget: the max is attained on a few faces, and sampling them finely finds it. 0 = off.
  int refine_faces = 64;      ///< [0, 2^16]; refine_faces x refine_samples at most 2^24
  int refine_samples = 1024;  ///< [1, 2^16]

  std::uint64_t seed = 1;      ///< sampling RNG seed (results are identical for any thread count)
  /// When non-empty: sample A only on these faces and measure A -> B only (error on a region).
  std::vector<int> faces_a = {};
  /// Called on the calling thread between blocks of 2^20 samples with the fraction done; throw
  /// from it to cancel (a job's time limit reaches a 20M-sample measure). Optional.
  std::function<void(double)> on_progress = {};
};

/// One-sided distances from the samples of one surface to the other.
struct OneSidedDistance {
  double max = 0;    ///< over all samples (vertices, edge and area samples, and the refinement's points)
  double mean = 0;   ///< area-weighted, over the area samples
  double rms = 0;
  long samples = 0;  ///< points measured, the refinement's included
};

/// Metro-style distances (Cignoni, Rocchini, Scopigno 1998), exact point-triangle distances
/// through uvbrush's own BVH (TriangleBvh).
struct HausdorffResult {
  OneSidedDistance a_to_b, b_to_a;  ///< b_to_a is empty when faces_a restricts the measure
  double max = 0;                   ///< max of the one-sided maxima (Hausdorff distance)
  double mean = 0;                  ///< max of the one-sided means (ALGORITHMS.md decision 16)
  double rms = 0;
  double diag = 0;                  ///< bounding-box diagonal of A
};

/// Throws InvalidInput on an empty mesh or a face id outside A.
/// Throws InvalidInput on a mesh without faces, a non-finite coordinate or a vertex index out of
/// range, and InvalidOption on options out of range.
HausdorffResult hausdorff(const TriMesh& A, const TriMesh& B, const HausdorffOptions& options = {});

/// The ranges of HausdorffOptions (samples in [0, 1e8]); throws InvalidOption.
void check_options(const HausdorffOptions& o);

}  // namespace uvbrush
