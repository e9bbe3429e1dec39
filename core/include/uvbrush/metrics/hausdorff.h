#pragma once

#include "uvbrush/mesh/tri_mesh.h"

#include <cstdint>
#include <functional>
#include <vector>

namespace uvbrush {

/// Settings of hausdorff().
struct HausdorffOptions {
  long samples = 0;            ///< area samples per direction; 0 = 10 * max(#F_A, #F_B) (Metro's default)
  std::uint64_t seed = 1;      ///< sampling RNG seed (results are identical for any thread count)
  /// When non-empty: sample A only on these faces and measure A -> B only (error on a region).
  std::vector<int> faces_a = {};
  /// Called on the calling thread between blocks of 2^20 samples with the fraction done; throw
  /// from it to cancel (a job's time limit reaches a 20M-sample measure). Optional.
  std::function<void(double)> on_progress = {};
};

/// One-sided distances from the samples of one surface to the other.
struct OneSidedDistance {
  double max = 0;    ///< over all samples (vertices, edge and area samples)
  double mean = 0;   ///< area-weighted, over the area samples
  double rms = 0;
  long samples = 0;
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
