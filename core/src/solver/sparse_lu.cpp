#include "uvbrush/solver/sparse_lu.h"

#include <Eigen/CholmodSupport>
#include <Eigen/KLUSupport>
#include <Eigen/SparseLU>
#include <Eigen/UmfPackSupport>
#include <dlfcn.h>
#include <malloc.h>

#include <cstdlib>
#include <string>

#include "uvbrush/errors.h"

namespace uvbrush {

LuBackend parse_lu_backend(const std::string& name) {
  if (name == "auto") return LuBackend::Auto;
  if (name == "umfpack") return LuBackend::Umfpack;
  if (name == "klu") return LuBackend::Klu;
  if (name == "eigen") return LuBackend::EigenLu;
  throw InvalidInput("solver: unknown LU backend '" + name + "' (expected auto, umfpack, klu or eigen)");
}

const char* to_string(LuBackend b) {
  switch (b) {
    case LuBackend::Auto: return "auto";
    case LuBackend::Umfpack: return "umfpack";
    case LuBackend::Klu: return "klu";
    case LuBackend::EigenLu: return "eigen";
  }
  return "?";
}

void tune_allocator_for_factorizations() {
  // Every numeric factorisation allocates and frees large work arrays. glibc would return them
  // to the kernel each time (mmap/trim), and the page faults of re-touching them cost about as
  // much as the factorisation itself on a VM; keeping the memory in the heap halves solve time.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
  // OpenBLAS's threads spin (sched_yield) between the small dense kernels of UMFPACK's fronts and
  // take the second core from TBB and the main thread: one BLAS thread measured 18% faster on the
  // 100k-face cut. Looked up at run time: the BLAS may be another implementation.
  using SetThreads = void (*)(int);
  if (auto set = reinterpret_cast<SetThreads>(::dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    if (!std::getenv("OPENBLAS_NUM_THREADS")) set(1);
}

struct SparseLuSolver::Impl {
  Eigen::UmfPackLU<Eigen::SparseMatrix<double>> umf;
  Eigen::KLU<Eigen::SparseMatrix<double>> klu;
  Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu;
  bool analyzed = false, factorized = false;
};

SparseLuSolver::SparseLuSolver(LuBackend backend) : backend_(backend), impl_(std::make_unique<Impl>()) {
  // Mesh systems have a symmetric pattern and a dominant diagonal: UMFPACK's symmetric strategy
  // (AMD on A + A', diagonal pivots preferred) factors them with much less fill than the default.
  const char* strategy = std::getenv("UVBRUSH_UMFPACK_STRATEGY");
  const char* ordering = std::getenv("UVBRUSH_UMFPACK_ORDERING");
  impl_->umf.umfpackControl()(UMFPACK_STRATEGY) = strategy ? std::atof(strategy) : UMFPACK_STRATEGY_SYMMETRIC;
  if (ordering) impl_->umf.umfpackControl()(UMFPACK_ORDERING) = std::atof(ordering);
  // No iterative refinement: the relative residual is checked by the caller (<= 1e-10 measured).
  impl_->umf.umfpackControl()(UMFPACK_IRSTEP) = 0;
}
SparseLuSolver::~SparseLuSolver() = default;
SparseLuSolver::SparseLuSolver(SparseLuSolver&&) noexcept = default;
SparseLuSolver& SparseLuSolver::operator=(SparseLuSolver&&) noexcept = default;

void SparseLuSolver::analyze(const Eigen::SparseMatrix<double>& A) {
  require(A.rows() == A.cols(), "SparseLuSolver::analyze", "matrix is not square");
  if (backend_ == LuBackend::Auto) backend_ = A.rows() < kAutoKluRows ? LuBackend::Klu : LuBackend::Umfpack;
  switch (backend_) {
    case LuBackend::Auto:  // resolved above
    case LuBackend::Umfpack: impl_->umf.analyzePattern(A); break;
    case LuBackend::Klu: impl_->klu.analyzePattern(A); break;
    case LuBackend::EigenLu: impl_->lu.analyzePattern(A); break;
  }
  impl_->analyzed = true;
  impl_->factorized = false;
}

void SparseLuSolver::factorize(const Eigen::SparseMatrix<double>& A) {
  if (!impl_->analyzed) analyze(A);
  Eigen::ComputationInfo info = Eigen::Success;
  switch (backend_) {
    case LuBackend::Auto:  // analyze() has resolved it
    case LuBackend::Umfpack: impl_->umf.factorize(A); info = impl_->umf.info(); break;
    case LuBackend::Klu: impl_->klu.factorize(A); info = impl_->klu.info(); break;
    case LuBackend::EigenLu: impl_->lu.factorize(A); info = impl_->lu.info(); break;
  }
  if (info != Eigen::Success)
    throw SolverFailure(std::string("sparse LU (") + to_string(backend_) + "): factorisation failed (singular matrix?)");
  impl_->factorized = true;
}

Eigen::MatrixXd SparseLuSolver::solve(const Eigen::MatrixXd& B) {
  if (!impl_->factorized) throw SolverFailure("sparse LU: solve() before factorize()");
  Eigen::MatrixXd X;
  Eigen::ComputationInfo info = Eigen::Success;
  switch (backend_) {
    case LuBackend::Auto:
    case LuBackend::Umfpack: X = impl_->umf.solve(B); info = impl_->umf.info(); break;
    case LuBackend::Klu: X = impl_->klu.solve(B); info = impl_->klu.info(); break;
    case LuBackend::EigenLu: X = impl_->lu.solve(B); info = impl_->lu.info(); break;
  }
  if (info != Eigen::Success || !X.allFinite())
    throw SolverFailure(std::string("sparse LU (") + to_string(backend_) + "): solve failed");
  return X;
}

struct SpdSolver::Impl {
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>> llt;
  bool analyzed = false, factorized = false;
};

SpdSolver::SpdSolver() : impl_(std::make_unique<Impl>()) {}
SpdSolver::~SpdSolver() = default;
SpdSolver::SpdSolver(SpdSolver&&) noexcept = default;
SpdSolver& SpdSolver::operator=(SpdSolver&&) noexcept = default;

void SpdSolver::analyze(const Eigen::SparseMatrix<double>& A) {
  require(A.rows() == A.cols(), "SpdSolver::analyze", "matrix is not square");
  impl_->llt.analyzePattern(A);
  impl_->analyzed = true;
}

void SpdSolver::factorize(const Eigen::SparseMatrix<double>& A) {
  if (!impl_->analyzed) analyze(A);
  impl_->llt.factorize(A);
  if (impl_->llt.info() != Eigen::Success) throw SolverFailure("CHOLMOD: matrix is not positive definite");
  impl_->factorized = true;
}

Eigen::MatrixXd SpdSolver::solve(const Eigen::MatrixXd& B) {
  if (!impl_->factorized) throw SolverFailure("CHOLMOD: solve() before factorize()");
  Eigen::MatrixXd X = impl_->llt.solve(B);
  if (impl_->llt.info() != Eigen::Success || !X.allFinite()) throw SolverFailure("CHOLMOD: solve failed");
  return X;
}

}  // namespace uvbrush
