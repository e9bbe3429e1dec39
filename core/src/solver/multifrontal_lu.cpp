#include "solver/multifrontal_lu.h"

#include <Eigen/Cholesky>
#include <cholmod.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <climits>
#include <cstddef>
#include <cmath>
#include <memory>

#include "uvbrush/errors.h"

// The Fortran BLAS / LAPACK that SuiteSparse links (OpenBLAS on Debian by setup.sh: kernels chosen
// for the CPU at run time, which a portable build of Eigen cannot do). The trailing lengths are
// gfortran's hidden arguments of the character flags (one character each).
extern "C" {
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, size_t uplo_len);
void dtrsm_(const char* side, const char* uplo, const char* transa, const char* diag, const int* m, const int* n,
            const double* alpha, const double* a, const int* lda, double* b, const int* ldb, size_t, size_t, size_t, size_t);
void dsyrk_(const char* uplo, const char* trans, const int* n, const int* k, const double* alpha, const double* a,
            const int* lda, const double* beta, double* c, const int* ldc, size_t, size_t);
void dgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k, const double* alpha,
            const double* a, const int* lda, const double* b, const int* ldb, const double* beta, double* c, const int* ldc,
            size_t, size_t);
}

namespace uvbrush::detail {
namespace {

using Strided = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

// Fronts (rows x eliminated columns) from this size on go to the BLAS, smaller ones stay with
// Eigen, whose calls cost less: on fandisk's Newton systems the factorisation took 18 % less time
// with the BLAS from 4096 than with Eigen alone (2048: 14 %, 16384: 9 %; README "Performance").
constexpr long long kBlasFrom = 4096;

// In-place LU without pivoting of the n x n block at A (leading dimension ld): unit lower L below
// the diagonal, U on and above it. Recursive halving, so that nearly all the work is Eigen's
// blocked triangular solves and matrix products. False when a pivot is not above `floor`.
bool lu_in_place(double* A, int n, int ld, double floor) {
  if (n <= 24) {
    for (int k = 0; k < n; ++k) {
      const double pivot = A[k + static_cast<long long>(k) * ld];
      if (!(pivot > floor) || !std::isfinite(pivot)) return false;
      const double inv = 1.0 / pivot;
      for (int i = k + 1; i < n; ++i) A[i + static_cast<long long>(k) * ld] *= inv;
      for (int j = k + 1; j < n; ++j) {
        const double u = A[k + static_cast<long long>(j) * ld];
        if (u == 0) continue;
        double* col = A + static_cast<long long>(j) * ld;
        const double* l = A + static_cast<long long>(k) * ld;
        for (int i = k + 1; i < n; ++i) col[i] -= l[i] * u;
      }
    }
    return true;
  }
  const int n1 = n / 2, n2 = n - n1;
  if (!lu_in_place(A, n1, ld, floor)) return false;
  double* A12 = A + static_cast<long long>(n1) * ld;
  double* A21 = A + n1;
  double* A22 = A + n1 + static_cast<long long>(n1) * ld;
  if (static_cast<long long>(n) * n1 >= kBlasFrom) {
    const double one = 1, minus_one = -1;
    dtrsm_("L", "L", "N", "U", &n1, &n2, &one, A, &ld, A12, &ld, 1, 1, 1, 1);
    dtrsm_("R", "U", "N", "N", &n2, &n1, &one, A, &ld, A21, &ld, 1, 1, 1, 1);
    dgemm_("N", "N", &n2, &n2, &n1, &minus_one, A21, &ld, A12, &ld, &one, A22, &ld, 1, 1);
  } else {
    Strided M11(A, n1, n1, Eigen::OuterStride<>(ld)), M12(A12, n1, n2, Eigen::OuterStride<>(ld)),
        M21(A21, n2, n1, Eigen::OuterStride<>(ld)), M22(A22, n2, n2, Eigen::OuterStride<>(ld));
    M11.triangularView<Eigen::UnitLower>().solveInPlace(M12);
    M11.triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(M21);
    M22.noalias() -= M21 * M12;
  }
  return lu_in_place(A22, n2, ld, floor);
}

struct CholmodCommon {
  cholmod_common c;
  CholmodCommon() { cholmod_start(&c); }
  ~CholmodCommon() { cholmod_finish(&c); }
  CholmodCommon(const CholmodCommon&) = delete;
  CholmodCommon& operator=(const CholmodCommon&) = delete;
};

}  // namespace

void MultifrontalLu::analyze(const Eigen::SparseMatrix<double>& A, int block, bool symmetric, const std::vector<int>* ordering) {
  require(A.rows() == A.cols(), "MultifrontalLu::analyze", "matrix is not square");
  require(A.isCompressed(), "MultifrontalLu::analyze", "matrix is not compressed");
  require(block >= 1 && A.rows() % block == 0, "MultifrontalLu::analyze", "the block size does not divide the matrix size");
  const int n = static_cast<int>(A.rows()), nb = n / block;
  std::vector<int> given;  // checked before any state changes: a refused order leaves the last analysis
  if (ordering) {
    require(static_cast<int>(ordering->size()) == nb, "MultifrontalLu::analyze", "the given ordering has the wrong size");
    std::vector<char> seen(static_cast<size_t>(nb), 0);
    for (int k : *ordering) {
      require(k >= 0 && k < nb && !seen[static_cast<size_t>(k)], "MultifrontalLu::analyze", "the given ordering is not a permutation");
      seen[static_cast<size_t>(k)] = 1;
    }
    given = *ordering;
  }
  n_ = -1;
  block_ = block;
  perm_.clear();
  factorized_ = false;
  stashed_.clear();
  symmetric_ = symmetric;

  // Upper triangle of the pattern of A + A' with the whole diagonal, on the graph of the
  // block x block blocks: CHOLMOD analyses it as the pattern of a symmetric matrix, and the
  // structure of the scalar factor is its expansion (each block row and column becomes `block`).
  // Two passes into one CSR with repeats (no list per column: their allocations cost more than the
  // rest of the loop), then each short column sorted and made unique in place.
  std::vector<int> up_at(static_cast<size_t>(nb) + 1, 0), up;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> put;
    if (pass == 1) {
      for (int b = 0; b < nb; ++b) up_at[static_cast<size_t>(b) + 1] += up_at[static_cast<size_t>(b)];
      up.resize(static_cast<size_t>(up_at[static_cast<size_t>(nb)]));
      put.assign(up_at.begin(), up_at.end() - 1);
    }
    auto add = [&](int col, int row) {
      if (pass == 0) ++up_at[static_cast<size_t>(col) + 1];
      else up[static_cast<size_t>(put[static_cast<size_t>(col)]++)] = row;
    };
    for (int j = 0; j < n; ++j) {
      const int jb = j / block;
      if (j % block == 0) add(jb, jb);
      for (Eigen::SparseMatrix<double>::InnerIterator it(A, j); it; ++it) {
        const int ib = static_cast<int>(it.row()) / block;
        if (ib < jb) add(jb, ib);
        else if (ib > jb) add(ib, jb);
      }
    }
  }
  size_t nnz = 0;
  for (int b = 0; b < nb; ++b) {
    int* first = up.data() + up_at[static_cast<size_t>(b)];
    int* last = up.data() + up_at[static_cast<size_t>(b) + 1];
    std::sort(first, last);
    last = std::unique(first, last);
    const int kept = static_cast<int>(last - first);
    if (up.data() + nnz != first) std::copy(first, last, up.data() + nnz);  // to an earlier place
    up_at[static_cast<size_t>(b)] = static_cast<int>(nnz);
    nnz += static_cast<size_t>(kept);
  }
  up_at[static_cast<size_t>(nb)] = static_cast<int>(nnz);
  CholmodCommon cc;
  cholmod_common* c = &cc.c;
  c->supernodal = CHOLMOD_SUPERNODAL;
  c->postorder = 1;
  c->print = 0;  // its failures become SolverFailure; nothing on stdout (a --json reader's stream)
  // AMD, as UMFPACK's symmetric strategy: METIS's nested dissection gave 7% less fill on the
  // 100k-face torus but took longer to compute than it saved (README "tried and dropped").
  c->nmethods = 1;
  c->method[0].ordering = given.empty() ? CHOLMOD_AMD : CHOLMOD_GIVEN;
  cholmod_sparse* S = cholmod_allocate_sparse(static_cast<size_t>(nb), static_cast<size_t>(nb), nnz, 1, 1, 1, CHOLMOD_PATTERN, c);
  if (!S) throw SolverFailure("multifrontal LU: out of memory in the analysis");
  {
    std::copy(up_at.begin(), up_at.end(), static_cast<int*>(S->p));
    std::copy(up.begin(), up.begin() + static_cast<long long>(nnz), static_cast<int*>(S->i));
  }
  up = {};
  cholmod_factor* L = given.empty() ? cholmod_analyze(S, c) : cholmod_analyze_p(S, given.data(), nullptr, 0, c);
  cholmod_free_sparse(&S, c);
  if (!L || !L->is_super) {
    if (L) cholmod_free_factor(&L, c);
    throw SolverFailure("multifrontal LU: CHOLMOD's supernodal analysis failed (status " + std::to_string(c->status) + ")");
  }
  // The block structure expanded to scalars: permuted block k is scalars block*k .. block*k+block-1.
  const int nsb = static_cast<int>(L->nsuper);
  const int* Bperm = static_cast<const int*>(L->Perm);
  const int* Bsuper = static_cast<const int*>(L->super);
  const int* Bpi = static_cast<const int*>(L->pi);
  const int* Bs = static_cast<const int*>(L->s);
  std::vector<int> xperm(static_cast<size_t>(n)), xsuper(static_cast<size_t>(nsb) + 1), xpi(static_cast<size_t>(nsb) + 1);
  std::vector<int> xs(static_cast<size_t>(Bpi[nsb]) * block);
  for (int k = 0; k < nb; ++k)
    for (int q = 0; q < block; ++q) xperm[static_cast<size_t>(block * k + q)] = block * Bperm[k] + q;
  for (int s = 0; s <= nsb; ++s) xsuper[static_cast<size_t>(s)] = block * Bsuper[s], xpi[static_cast<size_t>(s)] = block * Bpi[s];
  for (int e = 0; e < Bpi[nsb]; ++e)
    for (int q = 0; q < block; ++q) xs[static_cast<size_t>(block * e + q)] = block * Bs[e] + q;
  const int* Lperm = xperm.data();
  const int* Lsuper = xsuper.data();
  const int* Lpi = xpi.data();
  const int* Ls = xs.data();
  const int ns = nsb;
  perm_.assign(Lperm, Lperm + n);
  rows_.assign(Ls, Ls + Lpi[ns]);
  nodes_.assign(static_cast<size_t>(ns), Node{});
  std::vector<int> node_of_col(static_cast<size_t>(n));
  flops_ = 0;
  long long at = 0;
  for (int s = 0; s < ns; ++s) {
    Node& d = nodes_[static_cast<size_t>(s)];
    d.first_col = Lsuper[s];
    d.n_cols = Lsuper[s + 1] - Lsuper[s];
    d.n_rows = Lpi[s + 1] - Lpi[s];
    d.rows_at = Lpi[s];
    if (static_cast<long long>(d.n_rows) * d.n_rows >= INT_MAX) {
      cholmod_free_factor(&L, c);
      throw SolverFailure("multifrontal LU: a front of " + std::to_string(d.n_rows) + " rows is too large");
    }
    for (int k = d.first_col; k < d.first_col + d.n_cols; ++k) node_of_col[static_cast<size_t>(k)] = s;
    d.l_at = at;
    at += static_cast<long long>(d.n_rows) * d.n_cols;
    d.u_at = at;
    if (!symmetric_) at += static_cast<long long>(d.n_cols) * (d.n_rows - d.n_cols);  // LL': no U
    const double nc = d.n_cols, r = d.n_rows - d.n_cols;
    d.subtree_flops = symmetric_ ? 1.0 / 3.0 * nc * nc * nc + nc * nc * r + nc * r * r
                                 : 2.0 / 3.0 * nc * nc * nc + 2 * nc * nc * r + 2 * nc * r * r;
    flops_ += d.subtree_flops;
  }
  cholmod_free_factor(&L, c);
  values_size_ = static_cast<size_t>(at);

  // Elimination tree of the supernodes: the parent holds the first row below the own columns.
  std::vector<int> n_children(static_cast<size_t>(ns) + 1, 0);
  for (int s = 0; s < ns; ++s) {
    Node& d = nodes_[static_cast<size_t>(s)];
    d.parent = d.n_rows > d.n_cols ? node_of_col[static_cast<size_t>(rows_[static_cast<size_t>(d.rows_at + d.n_cols)])] : -1;
    d.first_descendant = s;
    if (d.parent >= 0) ++n_children[static_cast<size_t>(d.parent)];
  }
  children_at_.assign(static_cast<size_t>(ns) + 1, 0);
  for (int s = 0; s < ns; ++s) children_at_[static_cast<size_t>(s) + 1] = children_at_[static_cast<size_t>(s)] + n_children[static_cast<size_t>(s)];
  children_.assign(static_cast<size_t>(children_at_[static_cast<size_t>(ns)]), -1);
  std::vector<int> fill(children_at_.begin(), children_at_.end() - 1);
  std::vector<int> subtree_size(static_cast<size_t>(ns), 1);
  for (int s = 0; s < ns; ++s) {
    Node& d = nodes_[static_cast<size_t>(s)];
    if (d.parent < 0) continue;
    require(d.parent > s, "MultifrontalLu::analyze", "supernode tree is not ordered children first");
    children_[static_cast<size_t>(fill[static_cast<size_t>(d.parent)]++)] = s;
    Node& p = nodes_[static_cast<size_t>(d.parent)];
    p.first_descendant = std::min(p.first_descendant, d.first_descendant);
    p.subtree_flops += d.subtree_flops;
    subtree_size[static_cast<size_t>(d.parent)] += subtree_size[static_cast<size_t>(s)];
  }
  contiguous_subtrees_ = true;
  for (int s = 0; s < ns; ++s)
    if (s - nodes_[static_cast<size_t>(s)].first_descendant + 1 != subtree_size[static_cast<size_t>(s)]) contiguous_subtrees_ = false;

  // Where every entry of A goes: the front of the supernode owning min(row, column) after the
  // permutation, and where each child's contribution rows sit in its parent's front.
  std::vector<int> iperm(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) iperm[static_cast<size_t>(perm_[static_cast<size_t>(k)])] = k;
  const int nnzA = static_cast<int>(A.nonZeros());
  auto owner_of = [&](int p, int j) {
    return node_of_col[static_cast<size_t>(std::min(iperm[static_cast<size_t>(A.innerIndexPtr()[p])], iperm[static_cast<size_t>(j)]))];
  };
  assembly_at_.assign(static_cast<size_t>(ns) + 1, 0);
  for (int j = 0; j < n; ++j)
    for (int p = A.outerIndexPtr()[j]; p < A.outerIndexPtr()[j + 1]; ++p) ++assembly_at_[static_cast<size_t>(owner_of(p, j)) + 1];
  for (int s = 0; s < ns; ++s) assembly_at_[static_cast<size_t>(s) + 1] += assembly_at_[static_cast<size_t>(s)];
  // No temporaries of A's size (their first touch costs more than the loops): assembly_dst_ holds
  // each entry's column until its front offset replaces it below.
  assembly_src_.assign(static_cast<size_t>(nnzA), 0);
  assembly_dst_.assign(static_cast<size_t>(nnzA), 0);
  {
    std::vector<long long> put(assembly_at_.begin(), assembly_at_.end() - 1);
    for (int j = 0; j < n; ++j)
      for (int p = A.outerIndexPtr()[j]; p < A.outerIndexPtr()[j + 1]; ++p) {
        const long long q = put[static_cast<size_t>(owner_of(p, j))]++;
        assembly_src_[static_cast<size_t>(q)] = p;
        assembly_dst_[static_cast<size_t>(q)] = j;
      }
  }
  relative_at_.assign(static_cast<size_t>(ns) + 1, 0);
  for (int s = 0; s < ns; ++s) {
    const Node& d = nodes_[static_cast<size_t>(s)];
    relative_at_[static_cast<size_t>(s) + 1] = relative_at_[static_cast<size_t>(s)] + (d.n_rows - d.n_cols);
  }
  relative_.assign(static_cast<size_t>(relative_at_[static_cast<size_t>(ns)]), -1);
  std::vector<int> local(static_cast<size_t>(n), -1);
  // L L' reads only the lower triangle of each front: the entries above it are dropped here
  // (compacting the lists in place), and fronts and contributions are kept lower only.
  long long kept = 0;
  for (int s = 0; s < ns; ++s) {
    const Node& d = nodes_[static_cast<size_t>(s)];
    const int* rows = rows_.data() + d.rows_at;
    for (int a = 0; a < d.n_rows; ++a) local[static_cast<size_t>(rows[a])] = a;
    // CHOLMOD lists each supernode's rows in increasing order, so the local order of a front follows
    // the global one and a child's lower triangle lands in its parent's (the extend-add relies on it).
    for (int a = 1; a < d.n_rows; ++a) require(rows[a - 1] < rows[a], "MultifrontalLu::analyze", "a supernode's rows are not sorted");
    const long long begin = assembly_at_[static_cast<size_t>(s)], end = assembly_at_[static_cast<size_t>(s) + 1];
    assembly_at_[static_cast<size_t>(s)] = kept;
    for (long long q = begin; q < end; ++q) {
      const int p = assembly_src_[static_cast<size_t>(q)];
      const int li = local[static_cast<size_t>(iperm[static_cast<size_t>(A.innerIndexPtr()[p])])];
      const int lj = local[static_cast<size_t>(iperm[static_cast<size_t>(assembly_dst_[static_cast<size_t>(q)])])];
      require(li >= 0 && lj >= 0, "MultifrontalLu::analyze", "an entry of A falls outside its front");
      if (symmetric_ && li < lj) continue;
      assembly_src_[static_cast<size_t>(kept)] = p;
      assembly_dst_[static_cast<size_t>(kept)] = li + lj * d.n_rows;
      ++kept;
    }
    for (int q = children_at_[static_cast<size_t>(s)]; q < children_at_[static_cast<size_t>(s) + 1]; ++q) {
      const int ch = children_[static_cast<size_t>(q)];
      const Node& dc = nodes_[static_cast<size_t>(ch)];
      const int* crows = rows_.data() + dc.rows_at + dc.n_cols;
      int* rel = relative_.data() + relative_at_[static_cast<size_t>(ch)];
      for (int a = 0; a < dc.n_rows - dc.n_cols; ++a) {
        rel[a] = local[static_cast<size_t>(crows[a])];
        require(rel[a] >= 0, "MultifrontalLu::analyze", "a child's contribution falls outside its parent's front");
      }
    }
    for (int a = 0; a < d.n_rows; ++a) local[static_cast<size_t>(rows[a])] = -1;
  }
  assembly_at_[static_cast<size_t>(ns)] = kept;
  assembly_src_.resize(static_cast<size_t>(kept));
  assembly_dst_.resize(static_cast<size_t>(kept));
  nnz_ = nnzA;
  n_ = n;
}

void MultifrontalLu::factor_node(int s, const double* Ax, std::vector<std::vector<double>>& contribution) {
  if (failed_.load(std::memory_order_relaxed)) return;
  const Node& d = nodes_[static_cast<size_t>(s)];
  const int m = d.n_rows, nc = d.n_cols, r = m - nc;
  std::vector<double>& front = fronts_.local();
  if (front.size() < static_cast<size_t>(m) * m) front.resize(static_cast<size_t>(m) * m);
  double* F = front.data();
  if (symmetric_) {
    for (int j = 0; j < m; ++j) std::fill(F + static_cast<long long>(j) * m + j, F + static_cast<long long>(j + 1) * m, 0.0);
  } else {
    std::fill(F, F + static_cast<long long>(m) * m, 0.0);
  }
  for (long long q = assembly_at_[static_cast<size_t>(s)]; q < assembly_at_[static_cast<size_t>(s) + 1]; ++q)
    F[assembly_dst_[static_cast<size_t>(q)]] += Ax[assembly_src_[static_cast<size_t>(q)]];
  for (int q = children_at_[static_cast<size_t>(s)]; q < children_at_[static_cast<size_t>(s) + 1]; ++q) {
    const int ch = children_[static_cast<size_t>(q)];
    std::vector<double>& cb = contribution[static_cast<size_t>(ch)];
    const Node& dc = nodes_[static_cast<size_t>(ch)];
    const int rc = dc.n_rows - dc.n_cols;
    const int* rel = relative_.data() + relative_at_[static_cast<size_t>(ch)];
    for (int b = 0; b < rc; ++b) {  // rel is increasing: a lower contribution lands in the lower front
      double* dst = F + static_cast<long long>(rel[b]) * m;
      const double* src = cb.data() + static_cast<long long>(b) * rc;
      for (int a = symmetric_ ? b : 0; a < rc; ++a) dst[rel[a]] += src[a];
    }
    std::vector<double>().swap(cb);
  }
  Strided front_m(F, m, m, Eigen::OuterStride<>(m));
  if (symmetric_) {
    // L11 L11' = F11, L21 = F21 L11'^-1, the contribution F22 - L21 L21' (lower half only).
    Eigen::Ref<Eigen::MatrixXd> F11(front_m.topLeftCorner(nc, nc));
    const bool blas = static_cast<long long>(m) * nc >= kBlasFrom;
    bool ok;
    if (blas) {
      int info = 0;
      dpotrf_("L", &nc, F, &m, &info, 1);
      ok = info == 0;
    } else {
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(F11);
      ok = llt.info() == Eigen::Success;
    }
    if (!ok || !(F11.diagonal().array().square() > pivot_floor_).all() || !F11.diagonal().allFinite()) {
      failed_ = true;
      return;
    }
    if (r > 0) {
      auto F21 = front_m.bottomLeftCorner(r, nc);
      std::vector<double>& cb = contribution[static_cast<size_t>(s)];
      cb.resize(static_cast<size_t>(r) * r);
      Eigen::Map<Eigen::MatrixXd> C(cb.data(), r, r);
      C.triangularView<Eigen::Lower>() = front_m.bottomRightCorner(r, r);
      if (blas) {
        const double one = 1, minus_one = -1;
        dtrsm_("R", "L", "T", "N", &r, &nc, &one, F, &m, F + nc, &m, 1, 1, 1, 1);
        dsyrk_("L", "N", &r, &nc, &minus_one, F + nc, &m, &one, cb.data(), &r, 1, 1);
      } else {
        F11.triangularView<Eigen::Lower>().adjoint().solveInPlace<Eigen::OnTheRight>(F21);
        C.selfadjointView<Eigen::Lower>().rankUpdate(F21, -1.0);
      }
    }
    Eigen::Map<Eigen::MatrixXd>(values_.data() + d.l_at, m, nc) = front_m.leftCols(nc);
    return;
  }
  if (!lu_in_place(F, nc, m, pivot_floor_)) {
    failed_ = true;
    return;
  }
  if (r > 0) {
    auto F11 = front_m.topLeftCorner(nc, nc);
    auto F12 = front_m.topRightCorner(nc, r);
    auto F21 = front_m.bottomLeftCorner(r, nc);
    std::vector<double>& cb = contribution[static_cast<size_t>(s)];
    cb.resize(static_cast<size_t>(r) * r);
    Eigen::Map<Eigen::MatrixXd> C(cb.data(), r, r);
    C = front_m.bottomRightCorner(r, r);
    if (static_cast<long long>(m) * nc >= kBlasFrom) {
      const double one = 1, minus_one = -1;
      dtrsm_("L", "L", "N", "U", &nc, &r, &one, F, &m, F12.data(), &m, 1, 1, 1, 1);
      dtrsm_("R", "U", "N", "N", &r, &nc, &one, F, &m, F21.data(), &m, 1, 1, 1, 1);
      dgemm_("N", "N", &r, &r, &nc, &minus_one, F21.data(), &m, F12.data(), &m, &one, cb.data(), &r, 1, 1);
    } else {
      F11.triangularView<Eigen::UnitLower>().solveInPlace(F12);
      F11.triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(F21);
      C.noalias() -= F21 * F12;
    }
    Eigen::Map<Eigen::MatrixXd>(values_.data() + d.u_at, nc, r) = F12;
  }
  Eigen::Map<Eigen::MatrixXd>(values_.data() + d.l_at, m, nc) = front_m.leftCols(nc);
}

void MultifrontalLu::factor_range(int first, int last, const double* Ax, std::vector<std::vector<double>>& contribution) {
  for (int s = first; s <= last; ++s) factor_node(s, Ax, contribution);
}

// Factorises the subtree of s: subtrees of more than `grain` flops run as parallel tasks, chains
// of single large children are walked in a loop (no recursion depth for long chains).
void MultifrontalLu::factor_subtree(int s, const double* Ax, std::vector<std::vector<double>>& contribution, double grain) {
  std::vector<int> path;
  int t = s;
  for (;;) {
    path.push_back(t);
    const Node& d = nodes_[static_cast<size_t>(t)];
    if (d.subtree_flops < grain) {
      path.pop_back();
      factor_range(d.first_descendant, t, Ax, contribution);
      break;
    }
    int n_big = 0, big = -1;
    for (int q = children_at_[static_cast<size_t>(t)]; q < children_at_[static_cast<size_t>(t) + 1]; ++q)
      if (nodes_[static_cast<size_t>(children_[static_cast<size_t>(q)])].subtree_flops >= grain) ++n_big, big = children_[static_cast<size_t>(q)];
    if (n_big == 1) {
      for (int q = children_at_[static_cast<size_t>(t)]; q < children_at_[static_cast<size_t>(t) + 1]; ++q) {
        const int ch = children_[static_cast<size_t>(q)];
        if (ch != big) factor_range(nodes_[static_cast<size_t>(ch)].first_descendant, ch, Ax, contribution);
      }
      t = big;
      continue;
    }
    tbb::task_group g;
    for (int q = children_at_[static_cast<size_t>(t)]; q < children_at_[static_cast<size_t>(t) + 1]; ++q) {
      const int ch = children_[static_cast<size_t>(q)];
      g.run([this, ch, Ax, &contribution, grain] { factor_subtree(ch, Ax, contribution, grain); });
    }
    g.wait();
    break;
  }
  for (auto it = path.rbegin(); it != path.rend(); ++it) factor_node(*it, Ax, contribution);
}

bool MultifrontalLu::factorize(const Eigen::SparseMatrix<double>& A) {
  require(analyzed() && A.rows() == n_ && A.nonZeros() == nnz_, "MultifrontalLu::factorize",
          "matrix does not have the analysed pattern");
  factorized_ = false;
  failed_ = false;
  values_.resize(values_size_);
  double scale = 0;
  for (Eigen::Index p = 0; p < A.nonZeros(); ++p) scale = std::max(scale, std::abs(A.valuePtr()[p]));
  // A pivot this small relative to the largest entry means cancellation: leave it to a pivoting LU.
  pivot_floor_ = 1e-12 * scale;
  std::vector<std::vector<double>> contribution(nodes_.size());
  const double* Ax = A.valuePtr();
  const int ns = static_cast<int>(nodes_.size());
  if (!contiguous_subtrees_) {
    factor_range(0, ns - 1, Ax, contribution);
  } else {
    // About 64 tasks' worth of work: enough to balance two to eight cores, few enough to be cheap.
    const double grain = std::max(2e6, flops_ / 64);
    tbb::task_group g;
    for (int s = 0; s < ns; ++s)
      if (nodes_[static_cast<size_t>(s)].parent < 0) g.run([this, s, Ax, &contribution, grain] { factor_subtree(s, Ax, contribution, grain); });
    g.wait();
  }
  if (failed_) return false;
  factorized_ = true;
  return true;
}

void MultifrontalLu::solve_in_place(Eigen::MatrixXd& B) const {
  require(factorized_ && B.rows() == n_, "MultifrontalLu::solve", "not factorised, or wrong number of rows");
  // L L': column by column, each column of a node's L read once per sweep as a contiguous run
  // (the nodes are a few columns wide: a dense kernel per node costs more than it does).
  auto one_symmetric = [&](Eigen::Index col) {
    std::vector<double> y(static_cast<size_t>(n_));
    for (int k = 0; k < n_; ++k) y[static_cast<size_t>(k)] = B(perm_[static_cast<size_t>(k)], col);
    for (const Node& d : nodes_) {  // forward: L y = P b
      const int m = d.n_rows, nc = d.n_cols;
      const double* L = values_.data() + d.l_at;
      const int* rows = rows_.data() + d.rows_at;
      double* ys = y.data() + d.first_col;
      for (int c = 0; c < nc; ++c, L += m) {
        const double x = ys[c] /= L[c];
        for (int i = c + 1; i < nc; ++i) ys[i] -= L[i] * x;
        for (int a = nc; a < m; ++a) y[static_cast<size_t>(rows[a])] -= L[a] * x;
      }
    }
    for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {  // backward: L' x = y
      const Node& d = *it;
      const int m = d.n_rows, nc = d.n_cols;
      const int* rows = rows_.data() + d.rows_at;
      double* ys = y.data() + d.first_col;
      for (int c = nc - 1; c >= 0; --c) {
        const double* L = values_.data() + d.l_at + static_cast<long long>(c) * m;
        double x = ys[c];
        for (int i = c + 1; i < nc; ++i) x -= L[i] * ys[i];
        for (int a = nc; a < m; ++a) x -= L[a] * y[static_cast<size_t>(rows[a])];
        ys[c] = x / L[c];
      }
    }
    for (int k = 0; k < n_; ++k) B(perm_[static_cast<size_t>(k)], col) = y[static_cast<size_t>(k)];
  };
  auto one = [&](Eigen::Index col) {  // LU: dense kernels per node
    if (symmetric_) return one_symmetric(col);
    Eigen::VectorXd y(n_);
    for (int k = 0; k < n_; ++k) y(k) = B(perm_[static_cast<size_t>(k)], col);
    Eigen::VectorXd t;
    for (const Node& d : nodes_) {  // forward: L y = P b
      const int m = d.n_rows, nc = d.n_cols, r = m - nc;
      Eigen::Map<const Eigen::MatrixXd> Lm(values_.data() + d.l_at, m, nc);
      auto ys = y.segment(d.first_col, nc);
      Lm.topRows(nc).triangularView<Eigen::UnitLower>().solveInPlace(ys);
      if (r == 0) continue;
      t.noalias() = Lm.bottomRows(r) * ys;
      const int* rows = rows_.data() + d.rows_at + nc;
      for (int a = 0; a < r; ++a) y(rows[a]) -= t(a);
    }
    for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {  // backward: U x = y
      const Node& d = *it;
      const int m = d.n_rows, nc = d.n_cols, r = m - nc;
      Eigen::Map<const Eigen::MatrixXd> Lm(values_.data() + d.l_at, m, nc);
      auto ys = y.segment(d.first_col, nc);
      if (r > 0) {
        const int* rows = rows_.data() + d.rows_at + nc;
        t.resize(r);
        for (int a = 0; a < r; ++a) t(a) = y(rows[a]);
        ys.noalias() -= Eigen::Map<const Eigen::MatrixXd>(values_.data() + d.u_at, nc, r) * t;
      }
      Lm.topRows(nc).triangularView<Eigen::Upper>().solveInPlace(ys);
    }
    for (int k = 0; k < n_; ++k) B(perm_[static_cast<size_t>(k)], col) = y(k);
  };
  if (B.cols() > 1 && n_ >= 20000)
    tbb::parallel_for(Eigen::Index(0), B.cols(), one);
  else
    for (Eigen::Index c = 0; c < B.cols(); ++c) one(c);
}

void MultifrontalLu::stash() {
  if (!factorized_) return;
  stashed_.swap(values_);
  values_.clear();
  factorized_ = false;
}

bool MultifrontalLu::unstash() {
  if (stashed_.empty()) return false;
  values_.swap(stashed_);
  Values().swap(stashed_);
  factorized_ = true;
  return true;
}

void MultifrontalLu::release() {
  Values().swap(values_);
  fronts_.clear();
  factorized_ = false;
}

}  // namespace uvbrush::detail
