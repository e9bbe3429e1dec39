#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/solver/sparse_lu.h"

#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace uvbrush {

/// Spring constants of a convex-combination map (seed thesis eqs. 2.1-2.12).
enum class WeightKind {
  Tutte,      ///< uniform (Tutte 1963)
  Floater,    ///< shape-preserving (Floater 1997); the start of Yoshizawa et al. 2004
  MeanValue   ///< mean value coordinates (Floater 2003)
};
WeightKind parse_weight_kind(const std::string& name);
const char* to_string(WeightKind k);

/// Per-half-edge weights w[h] > 0 for every half-edge h leaving an interior vertex, 0 for the
/// others (#halfedges). Rows need not be normalised.
Eigen::VectorXd convex_weights(const TriMesh& disk, const Connectivity& conn, WeightKind kind);

/// Spring constants that reproduce a given map: per interior vertex, the mean value coordinates
/// of its UV position in its UV 1-ring. They are positive on any map without flipped or
/// degenerate triangles (each ring is star-shaped around its vertex; Floater 2003), and a
/// convex-combination solve with them and the map's boundary gives the map back (to round-off).
/// O(#faces), no solve: what a map read back (`assist --init`) or a map finished by Newton steps
/// hands to the spring re-solve. Same layout as convex_weights().
Eigen::VectorXd reproducing_weights(const TriMesh& disk, const Connectivity& conn, const Eigen::MatrixX2d& uv);

/// The linear system of a fixed-boundary convex-combination map, with its sparsity pattern
/// analysed once: every call of solve() only refills values, refactorises and solves u and v
/// together. Rows are normalised by their weight sums (same solution, better conditioning).
class ConvexMapSolver {
 public:
  /// `loop` lists the boundary vertices (fixed in solve()); every other referenced vertex is a row.
  /// `vertex_order` (optional): a fill-reducing elimination order of the vertices to use instead
  /// of computing one (vertices that are not rows are skipped; ignored unless it lists every row
  /// once). A cut growing by a path keeps its last disk's order this way (vertex_order() mapped
  /// through the wedges): an order restricted to fewer rows makes no more fill.
  ConvexMapSolver(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                  LuBackend backend = LuBackend::Auto, const std::vector<int>* vertex_order = nullptr);
  /// The analysis's elimination order as vertices (rows only); empty when the backend has none to
  /// share (not multifrontal).
  std::vector<int> vertex_order() const;
  ~ConvexMapSolver();
  ConvexMapSolver(ConvexMapSolver&&) noexcept;
  ConvexMapSolver& operator=(ConvexMapSolver&&) noexcept;

  /// UV of every vertex (#V by 2): boundary vertices at `boundary_uv` (#loop by 2, loop order),
  /// interior ones solving sum_j w_ij (u_i - u_j) = 0. Throws SolverFailure on a singular system.
  Eigen::MatrixX2d solve(const Eigen::VectorXd& halfedge_weights, const Eigen::MatrixX2d& boundary_uv);

  /// Sets the last factorisation aside with the values it was made from: a later solve() whose
  /// weights give exactly those values uses it instead of refactorising (UMFPACK only; returns
  /// false otherwise). The cut keeps the mean-value factorisation of its disk this way for the
  /// first solve of the square map.
  bool stash_factorization();
  /// Frees the current factorisation (memory), keeping the analysis and any stash.
  void release_factorization();

  int n_factorizations() const;
  /// Relative residual max |A x - b| / max |b| of the last solve.
  double last_residual() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A disk's analysed convex-map system with the connectivity it refers to, handed from
/// cut_to_disk() to parameterize() (CutResult::prepared). `busy` serialises its users.
struct PreparedConvexMap {
  std::unique_ptr<Connectivity> conn;
  std::unique_ptr<ConvexMapSolver> solver;
  std::mutex busy;
};

}  // namespace uvbrush
