#pragma once

#include "uvbrush/assist/regions.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/param/disk.h"

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace uvbrush {

/// Weighted stretch of the seed thesis (eqs. 3.1-3.5) of a per-wedge map of a disk: per-face
/// Lw(f) = w(f) L2(f), weighted vertex stretch Lw(v), normalised Lw(M) and the energy
/// Ew = sum w^2 A3 (a + c) / 2 that the descent minimises.
struct WeightedStretch {
  Eigen::VectorXd vertex;  ///< Lw(v) per wedge (+inf next to an invalid face)
  double mesh = 0;         ///< Lw(M), normalised like L2(M)
  double energy = 0;       ///< Ew (+inf if any face is invalid)
};
WeightedStretch weighted_stretch(const TriMesh& disk, const Eigen::MatrixX2d& uv, const Eigen::VectorXd& face_weight);

/// Settings of the random-descent re-parameterization (seed thesis 3.5, Sander et al. 2001).
struct DescentOptions {
  /// Projected Newton steps on Ew over all movable wedges at once, before the sweeps (reparam.cpp,
  /// NewtonPhase). 8 by measurement: R_a density x2 or more on fandisk's creases, a head ball on
  /// armadillo and the knight's labels, where 20 sweeps alone reach x0.83-x2.2 (README "The
  /// descent"). 0 = the thesis's vertex sweeps only.
  int global_steps = 8;
  /// Vertex passes after the Newton steps (the thesis's descent). 0 by default: after the Newton
  /// steps 5 passes raised R_a density by 0-3 % for 10-30 % more time (README).
  int max_sweeps = 0;
  /// Vertex passes run instead when the Newton steps stop early and max_sweeps is 0 (the sweeps
  /// need neither a factorisation nor a line search along the whole map). The Yoshizawa polish
  /// (StretchOptions::polish_steps) passes 0: it keeps what its Newton steps reached.
  int fallback_sweeps = 20;
  double relative_tolerance = 1e-5; ///< stop when a pass lowers Ew by less than this fraction
  std::uint64_t seed = 1;           ///< std::mt19937_64 seed of the random directions
  int max_evaluations = 24;         ///< golden-section evaluations per line search
  /// Line-search direction: the thesis's random one, or the negative gradient of Ew at the vertex
  /// (central differences). Gradient is the default: measured on fandisk's creases it doubles
  /// R_a's density in fewer sweeps (README).
  bool gradient_direction = true;
  /// Called after each Newton step and each pass (their running count, Ew). Optional.
  std::function<void(int, double)> on_sweep = {};
  /// Disk vertices in an elimination order of the mesh graph for the Newton system (e.g. the
  /// convex-combination solver's, ConvexMapSolver::vertex_order(): the same graph on the interior),
  /// instead of computing one; frozen vertices in it are skipped. Ignored unless it lists every
  /// movable wedge once. Optional. Not a setting of the method but work it need not repeat: the
  /// steps are the same with any order, up to round-off.
  std::vector<int> elimination_order = {};
};

/// What the descent did.
struct DescentResult {
  Eigen::MatrixX2d uv;            ///< per wedge; frozen wedges bit-identical to the input
  double energy_before = 0, energy_after = 0;
  int sweeps = 0;
  int global_steps = 0;           ///< Newton steps taken before the sweeps
  /// The Newton steps stopped before their budget or tolerance (a factorisation or line search
  /// failed, or the start map sits at the validity margin); 20 sweeps then ran if none were asked.
  bool newton_stopped = false;
  int moved = 0;                  ///< accepted vertex moves over all sweeps
  int frozen = 0;                 ///< wedges never moved (boundary, or on a fixed face)
  /// The Newton systems were Eigen's simplicial Cholesky (a given elimination order and under 2000
  /// movable vertices, or under 48 in natural order), not the multifrontal L L'.
  bool simplicial_newton = false;
};

/// Minimises Ew: first up to `global_steps` projected Newton steps over every movable wedge at once
/// (each clipped to the flip-free set, Armijo-accepted), then up to `max_sweeps` vertex passes,
/// highest Lw(v) first: a gradient or random direction, a golden-section line search up to the
/// longest incident UV edge inside the region where no incident triangle flips. Frozen: every boundary wedge (the square and its geometry-image constraints stay) and
/// every wedge of an R_f face. Deterministic for a seed. `labels` and `face_weight` are per face.
/// Throws InvalidInput if the start map has a flipped or degenerate face.
DescentResult descent_reparameterize(const TriMesh& disk, const Connectivity& disk_conn, const Eigen::MatrixX2d& uv,
                                     const Eigen::VectorXd& face_weight, const std::vector<Region>& labels,
                                     const DescentOptions& options = {});

/// Settings of the spring re-solve (seed thesis 3.6, eq. 3.6).
struct SpringOptions {
  int max_iterations = 10;          ///< re-solves at most; the first is always taken
  /// Exponent: D_ij /= Lw(v_j)^eta; 1 is eq. 3.6 literally. 0.5 by measurement: on fandisk's
  /// creases eta = 1 gives R_a density x4.5 at a global L2 of 4.34, eta = 0.5 density x2.6 at 1.66
  /// (the thesis reports 2.468 for its spring result). (0, 1]
  double eta = 0.5;
  /// A re-solve that raises Lw(M) is dropped and ends the loop; one that lowers it by less than
  /// this fraction is kept and ends it too. 0.03 by measurement: the round after such a gain was
  /// a rise on every case measured (fandisk, bunny, armadillo creases; the scale bench's tori), so
  /// this saves that solve without changing a result (README "Performance"). A search on the
  /// strength (adjust_ratio) stops its later solves by neither: they take the first solve's rounds.
  double relative_tolerance = 0.03;
  LuBackend backend = LuBackend::Auto;
};

/// The spring re-solve as a reusable object: the disk's system is analysed once, so each call
/// of run() (a brush stroke in the UI) only refills values, refactorises and solves.
class SpringReparameterizer {
 public:
  /// `weights` are the initial map's final per-half-edge spring constants (ParamResult::weights)
  /// and `uv` that map; the boundary is taken from `uv` and never changes, and neither do the
  /// wedges in `fixed` (R_f: constrained like the boundary, so they stay bit-identical).
  SpringReparameterizer(const TriMesh& disk, const Connectivity& disk_conn, const std::vector<int>& loop,
                        const Eigen::VectorXd& weights, const Eigen::MatrixX2d& uv, const SpringOptions& options = {},
                        const std::vector<int>& fixed = {});
  ~SpringReparameterizer();
  SpringReparameterizer(SpringReparameterizer&&) noexcept;
  SpringReparameterizer& operator=(SpringReparameterizer&&) noexcept;

  /// The re-solved map for these face weights (all 1: returns the initial map unchanged). A solve
  /// that folds a triangle (the fixed wedges are no convex boundary) is shortened to the longest
  /// flip-free step from the current map; SolverFailure if even 1/1024 of it folds. `rounds` > 0
  /// takes that many rounds (at most SpringOptions::max_iterations), stopping neither on the
  /// relative tolerance nor on a round that raises the energy slightly (one that more than doubles
  /// it still ends the run): the map is then a continuous function of the weights (except where
  /// R_f's constraints shorten a step, or at such a blow-up), as a search on the strength needs.
  Eigen::MatrixX2d run(const Eigen::VectorXd& face_weight, int rounds = 0);
  int last_iterations() const;
  /// Steps of the last run() shortened to keep every triangle (the R_f constraints can fold one).
  int last_shortened_steps() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The per-region report of an assisted map: faces, L2 stretch of the region, density (UV-area
/// share / 3D-area share) before and after, and the largest UV change of a wedge of the region.
struct RegionReport {
  int faces = 0;
  double l2_stretch = 0;
  double density_before = 0, density_after = 0;
  double max_uv_change = 0;
};
RegionReport region_report(const TriMesh& mesh, const Eigen::MatrixX3i& F_uv, const Eigen::MatrixX2d& before,
                           const Eigen::MatrixX2d& after, const std::vector<Region>& labels, Region which);

}  // namespace uvbrush
