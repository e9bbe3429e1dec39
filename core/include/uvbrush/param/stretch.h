#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/param/uv_map.h"

#include <functional>
#include <limits>
#include <vector>

namespace uvbrush {

/// Settings for minimize_stretch(). The defaults are the ones the CLI uses.
struct StretchOptions {
  /// Base spring constants of the first solve. Mean value (not [YBS04]'s Floater) and eta 0.5
  /// by measurement: camelhead 1.63 vs 1.79, face 1.372 vs 1.376, lilium 1.018 vs 1.019 (README).
  WeightKind start = WeightKind::MeanValue;
  int max_iterations = 30;   ///< reweighting rounds (0 = plain convex-combination map); >= 0
  double eta = 0.5;          ///< exponent of the reweighting w_ij / sigma_j^eta; (0, 1]
  bool damping = true;       ///< on a stretch rise halve eta and retry (down to 1/16) instead of stopping
  /// Damped retries only while the last accepted round gained at least this fraction of L2.
  /// 0.01 by measurement (README "Performance"): near convergence the retries almost never pay
  /// (17 shared meshes: L2 +0.1% at most, beetle 17 -> 15 solves; the 1M-face torus saves 3 of
  /// its 9 factorisations).
  double damping_min_gain = 0.01;
  /// Stop after a round that lowers L2 by less than this fraction (a round that raises it is
  /// retried damped). 1e-3 by measurement: the rounds after that gain < 0.5% of L2 at ~40% of
  /// the solves on large meshes (README "Performance").
  double relative_tolerance = 1e-3;
  /// Projected Newton steps on the L2 stretch itself (sum A3 L2^2, the border fixed, every step
  /// flip-free and Armijo-accepted; descent_reparameterize() with unit weights) after the last
  /// reweighting round. The reweighting stalls at a fixed point that is not the L2 minimum for
  /// its border: rounds after it rise even damped (halftunnel 1.193, rocker-arm 1.362, above
  /// CGAL's iterative authalic 1.186 / 1.358 on the same border). 2 by measurement on the
  /// shared meshes: the first step gains 1-7 % of L2, the second 1-5 % more, the fourth < 1 %,
  /// each at about one factorisation of twice the size (README "The polish"). Whenever
  /// polish_steps > 0 (and max_iterations > 0) the spring constants (StretchResult::weights) are
  /// reproducing_weights() of the final map, polished or not, as for a map read back. Not run
  /// when max_iterations is 0 (a plain convex-combination map stays one). A Newton system that
  /// cannot be factorised (memory) leaves the reweighted map. Cancellation reaches every step
  /// through on_round.
  int polish_steps = 2;
  /// No polish on disks with more vertices: the Hessian of 2n unknowns is what would set the peak
  /// (the 1.38M-face armadillo, 692k wedges: 4.17 GB with the polish against 2.4 GB without).
  int polish_max_vertices = 400'000;
  LuBackend backend = LuBackend::Auto;
  /// Give up after the first (unweighted) solve if its L2 is above this: the cut augmentation's
  /// screen of a trial that is clearly worse. StretchResult::screened_out tells.
  double screen_above = std::numeric_limits<double>::infinity();
  /// Called after each solve (round, L2 stretch of that solve, accepted?). Optional.
  std::function<void(int, double, bool)> on_round = {};
};

/// What minimize_stretch() produced and how it got there.
struct StretchResult {
  Eigen::MatrixX2d uv;                ///< #V by 2, one UV per disk vertex
  Eigen::VectorXd weights;            ///< final accepted per-half-edge weights (for the spring re-solve)
  std::vector<double> l2_history;     ///< L2 stretch of each accepted map, strictly decreasing
  double l2_stretch = 0;              ///< normalised L2 stretch of `uv`
  int rounds = 0;                     ///< solves after the first
  int polish_steps = 0;               ///< Newton steps of the polish taken (StretchOptions::polish_steps)
  double l2_before_polish = 0;        ///< L2 stretch of the last reweighting round
  int accepted_rounds = 0;
  int factorizations = 0;
  double max_residual = 0;
  bool screened_out = false;          ///< stopped after the first solve by screen_above            ///< worst relative residual of the linear solves
};

/// Per-vertex stretch sigma(v) = sqrt(sum A3 L2^2 / sum A3) over the faces of v (Yoshizawa et al.
/// 2004), #V; +inf where a face is flipped or degenerate.
Eigen::VectorXd vertex_stretch(const TriMesh& disk, const Eigen::MatrixX2d& uv);

/// Number of faces with signed UV area <= 0 (flipped or degenerate) in a per-vertex UV array.
int count_invalid_faces(const TriMesh& disk, const Eigen::MatrixX2d& uv);

/// Fast stretch-minimizing parameterization (Yoshizawa, Belyaev, Seidel 2004) of a disk with a
/// fixed convex boundary: solve, divide every spring constant w_ij by sigma_j^eta, re-solve, keep
/// the best map. Preconditions: `loop` is the disk's boundary, `boundary_uv` on a convex polygon
/// in loop order. Throws SolverFailure if a solve ever yields a flipped or degenerate triangle
/// (impossible in exact arithmetic for a convex boundary without chords on a side).
StretchResult minimize_stretch(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                               const Eigen::MatrixX2d& boundary_uv, const StretchOptions& options = {});

/// Same, reusing an existing solver (its pattern analysis) and starting weights.
StretchResult minimize_stretch(const TriMesh& disk, ConvexMapSolver& solver, const Eigen::VectorXd& start_weights,
                               const Eigen::MatrixX2d& boundary_uv, const StretchOptions& options,
                               const Connectivity& conn);

}  // namespace uvbrush
