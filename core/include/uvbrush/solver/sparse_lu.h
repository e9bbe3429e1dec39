#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>

namespace uvbrush {

/// Process-wide tuning for repeated factorisations, called once from main(): glibc malloc keeps
/// large freed blocks in the heap (no page faults re-touching work arrays), and OpenBLAS runs one
/// thread unless OPENBLAS_NUM_THREADS says otherwise (its spinning threads cost more than they give).
void tune_allocator_for_factorizations();

/// Which sparse LU factorisation backs SparseLuSolver.
enum class LuBackend {
  Auto,      ///< KLU below kAutoKluRows unknowns, UMFPACK above (the default; measured, README)
  Umfpack,   ///< SuiteSparse UMFPACK
  Klu,       ///< SuiteSparse KLU
  EigenLu    ///< Eigen's own SparseLU
};
/// Systems with fewer unknowns than this factor faster with KLU (uvbrush-bench param on the
/// shared meshes: 1.2-2.5x up to 5k unknowns, 0.8x at fandisk's 6.5k, 0.7x at camelhead's 11.6k).
inline constexpr int kAutoKluRows = 6000;

/// Parses "auto" / "umfpack" / "klu" / "eigen"; throws InvalidInput otherwise.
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

  /// Reads only the pattern of `A` (square, compressed, column-major).
  void analyze(const Eigen::SparseMatrix<double>& A);
  /// `A` must have the pattern given to analyze(). Throws SolverFailure when singular.
  void factorize(const Eigen::SparseMatrix<double>& A);
  /// Solves A X = B (#rows by k). Throws SolverFailure if not factorised or on failure.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B);
  LuBackend backend() const { return backend_; }

 private:
  struct Impl;
  LuBackend backend_;
  std::unique_ptr<Impl> impl_;
};

/// Symmetric positive definite solver (CHOLMOD supernodal LLT) with the same contract.
class SpdSolver {
 public:
  SpdSolver();
  ~SpdSolver();
  SpdSolver(SpdSolver&&) noexcept;
  SpdSolver& operator=(SpdSolver&&) noexcept;
  void analyze(const Eigen::SparseMatrix<double>& A);
  /// Throws SolverFailure if `A` is not positive definite.
  void factorize(const Eigen::SparseMatrix<double>& A);
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace uvbrush
