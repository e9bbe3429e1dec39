#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <vector>

namespace uvbrush {

/// Which sparse LU factorisation backs SparseLuSolver.
enum class LuBackend {
  Auto,      ///< dense below kAutoDenseRows, KLU below kAutoKluRows, multifrontal above (measured, README)
  Multifrontal,  ///< uvbrush's supernodal multifrontal LU without pivoting, for M-matrices, on all
                 ///< cores; falls back to UMFPACK for a factorisation whose pivots are unsafe
  Umfpack,   ///< SuiteSparse UMFPACK
  Klu,       ///< SuiteSparse KLU
  EigenLu,   ///< Eigen's own SparseLU
  Dense      ///< Eigen's dense partial-pivoting LU (tiny charts)
};
/// Systems with fewer unknowns than this factor faster with KLU than with the multifrontal LU
/// (`uvbrush param` solve time on the shared meshes: halftunnel's 0.8k unknowns 4 vs 7 ms, cow's
/// 2.7k 21 vs 20 ms, bunny's 3.5k 33 vs 22 ms, armadillo's 26k 1192 vs 307 ms).
inline constexpr int kAutoKluRows = 2000;
/// Below this many unknowns Auto uses a dense LU: sparse analysis and factorisation calls cost
/// more than the O(n^3) work (the 12-face cube: 23 -> 4 us for its Yoshizawa map).
inline constexpr int kAutoDenseRows = 48;
/// The dense LU stores n^2 values: asked for explicitly (--solver dense) it refuses larger systems.
inline constexpr int kMaxDenseRows = 5000;

/// Parses "auto" / "multifrontal" / "umfpack" / "klu" / "eigen" / "dense"; throws InvalidInput otherwise.
LuBackend parse_lu_backend(const std::string& name);
const char* to_string(LuBackend b);

/// Sparse LU for the non-symmetric convex-combination systems (Floater 1997, Yoshizawa et al.
/// 2004). analyze() once per sparsity pattern, factorize() once per set of values, solve() for
/// several right-hand sides (u and v together). One instance per thread.
class SparseLuSolver {
 public:
  explicit SparseLuSolver(LuBackend backend = LuBackend::Auto);
  ~SparseLuSolver();
  SparseLuSolver(SparseLuSolver&&) noexcept;
  SparseLuSolver& operator=(SparseLuSolver&&) noexcept;

  /// Reads only the pattern of `A` (square, compressed, column-major). `ordering` (optional): a
  /// fill-reducing order of A's rows to use instead of computing one, ordering[k] = the row
  /// eliminated k-th (the multifrontal backend only; the others order on their own).
  void analyze(const Eigen::SparseMatrix<double>& A, const std::vector<int>* ordering = nullptr);
  /// The last analysis's fill-reducing order (as `ordering` above): the multifrontal one, or KLU's
  /// column order (its AMD on A + A'); empty for the other backends.
  std::vector<int> ordering() const;
  /// `A` must have the pattern given to analyze(). Throws SolverFailure when singular.
  void factorize(const Eigen::SparseMatrix<double>& A);
  /// Solves A X = B (#rows by k). Throws SolverFailure if not factorised or on failure.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B);
  LuBackend backend() const { return backend_; }
  /// Multifrontal factorisations that fell back to UMFPACK since construction.
  int n_fallbacks() const;
  /// KLU factorisations since construction that kept the previous factorisation's pivots
  /// (klu_refactor: the pivot growth stayed below 1e6); the others pivoted anew.
  int n_refactorizations() const;

  /// Keeps the current factorisation aside (UMFPACK and multifrontal: both share one analysis)
  /// and leaves none current; returns false (and keeps nothing) for the other backends. One slot.
  bool stash();
  bool has_stash() const;
  /// Makes the stashed factorisation current again; `A` must hold the values it was made from
  /// (solve() only reads the factors). Returns false when nothing is stashed.
  bool unstash(const Eigen::SparseMatrix<double>& A);
  /// Frees the current factorisation (UMFPACK), keeping the analysis and the stash.
  void release();

 private:
  struct Impl;
  LuBackend backend_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace uvbrush
