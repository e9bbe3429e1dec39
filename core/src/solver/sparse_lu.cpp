#include "uvbrush/solver/sparse_lu.h"

#include <Eigen/KLUSupport>
#include <Eigen/LU>
#include <Eigen/SparseLU>
#include <tbb/parallel_for.h>
#include <umfpack.h>
#include <dlfcn.h>
#include <unistd.h>
#include <malloc.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "uvbrush/errors.h"
#include "solver/multifrontal_lu.h"

namespace uvbrush {

LuBackend parse_lu_backend(const std::string& name) {
  if (name == "auto") return LuBackend::Auto;
  if (name == "umfpack") return LuBackend::Umfpack;
  if (name == "klu") return LuBackend::Klu;
  if (name == "eigen") return LuBackend::EigenLu;
  if (name == "dense") return LuBackend::Dense;
  if (name == "multifrontal") return LuBackend::Multifrontal;
  throw InvalidInput("solver: unknown LU backend '" + name + "' (expected auto, multifrontal, umfpack, klu, eigen or dense)");
}

const char* to_string(LuBackend b) {
  switch (b) {
    case LuBackend::Auto: return "auto";
    case LuBackend::Umfpack: return "umfpack";
    case LuBackend::Klu: return "klu";
    case LuBackend::EigenLu: return "eigen";
    case LuBackend::Dense: return "dense";
    case LuBackend::Multifrontal: return "multifrontal";
  }
  return "?";
}

// UMFPACK through its C interface (not Eigen's wrapper), so that one symbolic analysis can back
// two numeric factorisations: the current one and a stashed one (stash()).
struct Umfpack {
  double control[UMFPACK_CONTROL];
  double info[UMFPACK_INFO];
  void* symbolic = nullptr;
  void* numeric = nullptr;
  void* stashed = nullptr;
  Umfpack() { umfpack_di_defaults(control); }
  ~Umfpack() { reset(); }
  /// Frees the factorisations and the analysis.
  void reset() {
    if (numeric) umfpack_di_free_numeric(&numeric);
    if (stashed) umfpack_di_free_numeric(&stashed);
    if (symbolic) umfpack_di_free_symbolic(&symbolic);
  }
  Umfpack(const Umfpack&) = delete;
  Umfpack& operator=(const Umfpack&) = delete;
};

// Eigen's KLU with its analysis's column order readable (klu_symbolic::Q: the AMD order of
// A + A', BTF being off) and a refactorisation. It reads Eigen 3.4's protected members
// (m_symbolic, m_numeric, m_common, m_info, m_factorizationIsOk).
struct Klu : Eigen::KLU<Eigen::SparseMatrix<double>> {
  int refactors = 0;  // factorisations that kept the previous pivots
  std::vector<int> column_order() const {
    if (!m_symbolic || !m_symbolic->Q) return {};
    return std::vector<int>(m_symbolic->Q, m_symbolic->Q + m_symbolic->n);
  }
  // A factorisation of A (the analysed pattern): after a first one, klu_refactor with its pivots,
  // which skips the pivot search and the depth-first searches of the left-looking LU (a mesh
  // system's values change, its pattern does not). Refactored pivots are kept only if the pivot
  // growth stays small (reciprocal growth > kMinRgrowth; a diagonally dominant system has growth
  // <= 2); otherwise, or if the refactorisation fails, a pivoting factorisation runs.
  bool refactor(const Eigen::SparseMatrix<double>& A) {
    constexpr double kMinRgrowth = 1e-6;
    require(A.isCompressed(), "SparseLuSolver::factorize", "matrix is not compressed");
    if (m_numeric && m_factorizationIsOk) {
      int* Ap = const_cast<int*>(A.outerIndexPtr());
      int* Ai = const_cast<int*>(A.innerIndexPtr());
      double* Ax = const_cast<double*>(A.valuePtr());
      // klu_refactor is true on a singular matrix unless halt_if_singular (the default): the
      // status says.
      const bool refactored = klu_refactor(Ap, Ai, Ax, m_symbolic, m_numeric, &m_common) && m_common.status == KLU_OK;
      if (refactored && klu_rgrowth(Ap, Ai, Ax, m_symbolic, m_numeric, &m_common) && m_common.rgrowth > kMinRgrowth) {
        m_info = Eigen::Success;
        ++refactors;
        return true;
      }
    }
    factorize(A);
    return m_info == Eigen::Success;
  }
};

struct SparseLuSolver::Impl {
  Umfpack umf;
  Klu klu;
  Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu;
  Eigen::PartialPivLU<Eigen::MatrixXd> dense;
  detail::MultifrontalLu mf;
  const Eigen::SparseMatrix<double>* A = nullptr;  // the matrix of the last factorize()
  bool analyzed = false, factorized = false;
  // Multifrontal only: the current factorisation is UMFPACK's, because a pivot was unsafe.
  bool fell_back = false;
  bool mf_unavailable = false;  // its analysis failed: every factorisation is UMFPACK's
  int n_fallbacks = 0;
  void analyze_umfpack(const Eigen::SparseMatrix<double>& A) {
    umf.reset();
    const int n = static_cast<int>(A.rows());
    const int status = umfpack_di_symbolic(n, n, A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(), &umf.symbolic, umf.control, umf.info);
    if (status != UMFPACK_OK) throw SolverFailure("sparse LU (umfpack): symbolic analysis failed (status " + std::to_string(status) + ")");
  }
  bool factorize_umfpack(const Eigen::SparseMatrix<double>& A) {
    if (umf.numeric) umfpack_di_free_numeric(&umf.numeric);
    const int status = umfpack_di_numeric(A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(), umf.symbolic, &umf.numeric, umf.control, umf.info);
    if (status == UMFPACK_OK) return true;
    if (umf.numeric) umfpack_di_free_numeric(&umf.numeric);
    return false;
  }
};

SparseLuSolver::SparseLuSolver(LuBackend backend) : backend_(backend), impl_(std::make_unique<Impl>()) {
  // Mesh systems have a symmetric pattern and a dominant diagonal: UMFPACK's symmetric strategy
  // (AMD on A + A', diagonal pivots preferred) factors them with much less fill than the default.
  const char* strategy = std::getenv("UVBRUSH_UMFPACK_STRATEGY");
  const char* ordering = std::getenv("UVBRUSH_UMFPACK_ORDERING");
  double* control = impl_->umf.control;
  control[UMFPACK_STRATEGY] = strategy ? std::atof(strategy) : UMFPACK_STRATEGY_SYMMETRIC;
  if (ordering) control[UMFPACK_ORDERING] = std::atof(ordering);
  // No iterative refinement: the relative residual is checked by the caller (<= 1e-10 measured).
  control[UMFPACK_IRSTEP] = 0;
}
SparseLuSolver::~SparseLuSolver() = default;
SparseLuSolver::SparseLuSolver(SparseLuSolver&&) noexcept = default;
SparseLuSolver& SparseLuSolver::operator=(SparseLuSolver&&) noexcept = default;

std::vector<int> SparseLuSolver::ordering() const {
  if (backend_ == LuBackend::Klu) return impl_->analyzed ? impl_->klu.column_order() : std::vector<int>{};
  if (backend_ != LuBackend::Multifrontal || impl_->mf_unavailable || !impl_->mf.analyzed()) return {};
  return impl_->mf.ordering();
}

void SparseLuSolver::analyze(const Eigen::SparseMatrix<double>& A, const std::vector<int>* ordering) {
  require(A.rows() == A.cols(), "SparseLuSolver::analyze", "matrix is not square");
  require(A.isCompressed(), "SparseLuSolver::analyze", "matrix is not compressed");
  if (backend_ == LuBackend::Auto)
    backend_ = A.rows() < kAutoDenseRows ? LuBackend::Dense : A.rows() < kAutoKluRows ? LuBackend::Klu : LuBackend::Multifrontal;
  impl_->analyzed = impl_->factorized = false;  // until this analysis succeeds
  impl_->fell_back = false;
  switch (backend_) {
    case LuBackend::Auto:  // resolved above
    case LuBackend::Multifrontal:
      impl_->umf.reset();  // a fallback analyses anew
      try {
        impl_->mf.analyze(A, 1, false, ordering);
        impl_->mf_unavailable = false;
      } catch (const SolverFailure&) {
        // CHOLMOD could not analyse it (memory, index range, a front too large): UMFPACK throughout.
        impl_->mf_unavailable = true;
        impl_->analyze_umfpack(A);
      }
      break;
    case LuBackend::Umfpack: impl_->analyze_umfpack(A); break;
    case LuBackend::Klu:
      // No block triangular pre-ordering: a connected mesh's system is one block, and BTF's search
      // for more cost a tenth of the analysis (the AMD order it leads to is the same).
      impl_->klu.kluCommon().btf = 0;
      impl_->klu.analyzePattern(A);
      break;
    case LuBackend::EigenLu: impl_->lu.analyzePattern(A); break;
    case LuBackend::Dense:
      if (A.rows() > kMaxDenseRows)
        throw InvalidInput("solver: the dense LU takes at most " + std::to_string(kMaxDenseRows) + " unknowns, this system has " +
                           std::to_string(A.rows()), Hint::AutoLuBackend);
      break;
  }
  impl_->analyzed = true;
  impl_->factorized = false;
}

void SparseLuSolver::factorize(const Eigen::SparseMatrix<double>& A) {
  if (!impl_->analyzed) analyze(A);
  Eigen::ComputationInfo info = Eigen::Success;
  switch (backend_) {
    case LuBackend::Auto:  // analyze() has resolved it
    case LuBackend::Multifrontal:
      impl_->fell_back = false;
      if (!impl_->mf_unavailable && impl_->mf.factorize(A)) break;
      // A pivot the no-pivoting LU cannot take (not an M-matrix): UMFPACK pivots.
      impl_->fell_back = true;
      if (!impl_->mf_unavailable) ++impl_->n_fallbacks;
      if (!impl_->umf.symbolic) impl_->analyze_umfpack(A);
      if (!impl_->factorize_umfpack(A)) info = Eigen::NumericalIssue;
      break;
    case LuBackend::Umfpack:
      if (!impl_->factorize_umfpack(A)) info = Eigen::NumericalIssue;
      break;
    case LuBackend::Klu:
      if (!impl_->klu.refactor(A)) info = Eigen::NumericalIssue;
      break;
    case LuBackend::EigenLu: impl_->lu.factorize(A); info = impl_->lu.info(); break;
    case LuBackend::Dense:
      impl_->dense.compute(Eigen::MatrixXd(A));
      // PartialPivLU does not report singularity: look for a vanishing pivot (the determinant
      // would underflow for large systems that are fine).
      if (!(impl_->dense.matrixLU().diagonal().cwiseAbs().minCoeff() > 0)) info = Eigen::NumericalIssue;
      break;
  }
  if (info != Eigen::Success) {
    impl_->factorized = false;
    throw SolverFailure(std::string("sparse LU (") + to_string(backend_) + "): factorisation failed (singular matrix?)");
  }
  impl_->A = &A;
  impl_->factorized = true;
}

bool SparseLuSolver::stash() {
  if (!impl_->factorized) return false;
  if (backend_ == LuBackend::Multifrontal && !impl_->fell_back) {
    impl_->mf.stash();
    impl_->factorized = false;
    return true;
  }
  if (backend_ != LuBackend::Umfpack) return false;
  Umfpack& u = impl_->umf;
  if (u.stashed) umfpack_di_free_numeric(&u.stashed);
  u.stashed = u.numeric;
  u.numeric = nullptr;
  impl_->factorized = false;
  return true;
}

int SparseLuSolver::n_fallbacks() const { return impl_->n_fallbacks; }

int SparseLuSolver::n_refactorizations() const { return impl_->klu.refactors; }

bool SparseLuSolver::has_stash() const { return impl_->umf.stashed != nullptr || impl_->mf.has_stash(); }

bool SparseLuSolver::unstash(const Eigen::SparseMatrix<double>& A) {
  if (backend_ == LuBackend::Multifrontal) {
    if (!impl_->mf.unstash()) return false;
    impl_->fell_back = false;
    impl_->A = &A;
    impl_->factorized = true;
    return true;
  }
  Umfpack& u = impl_->umf;
  if (!u.stashed) return false;
  if (u.numeric) umfpack_di_free_numeric(&u.numeric);
  u.numeric = u.stashed;
  u.stashed = nullptr;
  impl_->A = &A;
  impl_->factorized = true;
  return true;
}

void SparseLuSolver::release() {
  Umfpack& u = impl_->umf;
  if (u.numeric) umfpack_di_free_numeric(&u.numeric);
  impl_->mf.release();
  if (backend_ == LuBackend::Umfpack || backend_ == LuBackend::Multifrontal) impl_->factorized = false;
}

Eigen::MatrixXd SparseLuSolver::solve(const Eigen::MatrixXd& B) {
  if (!impl_->factorized) throw SolverFailure("sparse LU: solve() before factorize()");
  Eigen::MatrixXd X;
  Eigen::ComputationInfo info = Eigen::Success;
  LuBackend active = backend_;
  if (active == LuBackend::Multifrontal && impl_->fell_back) active = LuBackend::Umfpack;
  switch (active) {
    case LuBackend::Multifrontal:
      X = B;
      impl_->mf.solve_in_place(X);
      break;
    case LuBackend::Auto:
    case LuBackend::Umfpack: {
      Umfpack& u = impl_->umf;
      const Eigen::SparseMatrix<double>& A = *impl_->A;
      X.resize(B.rows(), B.cols());
      // One column per task: umfpack_di_solve only reads the factors (its workspace is its own),
      // so u and v are solved on both cores (50k unknowns: 13 -> 7 ms).
      std::vector<int> status(static_cast<size_t>(B.cols()), UMFPACK_OK);
      auto one = [&](Eigen::Index c) {
        double info_c[UMFPACK_INFO];
        status[static_cast<size_t>(c)] = umfpack_di_solve(UMFPACK_A, A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(),
                                                          X.col(c).data(), B.col(c).data(), u.numeric, u.control, info_c);
      };
      if (B.cols() > 1 && B.rows() >= 20000)
        tbb::parallel_for(Eigen::Index(0), B.cols(), one);
      else
        for (Eigen::Index c = 0; c < B.cols(); ++c) one(c);
      for (int st : status)
        if (st != UMFPACK_OK) info = Eigen::NumericalIssue;
      break;
    }
    case LuBackend::Klu: X = impl_->klu.solve(B); info = impl_->klu.info(); break;
    case LuBackend::EigenLu: X = impl_->lu.solve(B); info = impl_->lu.info(); break;
    case LuBackend::Dense: X = impl_->dense.solve(B); break;
  }
  if (info != Eigen::Success || !X.allFinite())
    throw SolverFailure(std::string("sparse LU (") + to_string(backend_) + "): solve failed");
  return X;
}

}  // namespace uvbrush
