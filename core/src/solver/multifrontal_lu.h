#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <tbb/enumerable_thread_specific.h>

#include <atomic>
#include <memory>
#include <utility>
#include <vector>

namespace uvbrush::detail {

/// An allocator whose resize() leaves doubles uninitialised: the factor storage is written whole by
/// the parallel factorisation, so its first touch (page faults, costly on a VM) is spread over the
/// cores instead of a serial zero fill.
template <class T>
struct UninitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

/// Supernodal multifrontal LU without pivoting, for matrices whose pattern is (made) symmetric and
/// whose diagonal pivots are safe: the non-singular M-matrices of convex-combination maps (Gaussian
/// elimination keeps every Schur complement an M-matrix, so the pivots stay positive and the growth
/// bounded). The symbolic part is CHOLMOD's (fill-reducing ordering, supernodes, elimination tree)
/// on the pattern of A + A'; L has that pattern and U its transpose. Independent subtrees of the
/// elimination tree are factorised on all cores (TBB); the dense kernels are Eigen's for small
/// fronts and the BLAS's (OpenBLAS) for large ones. Results do not depend on the number of TBB
/// threads (every front is assembled in a fixed order); with OpenBLAS on more than one thread of
/// its own the last bits can change with that count, so the CLI and tune_allocator_for_factorizations()
/// run it on one (it also shares the cores with TBB better).
class MultifrontalLu {
 public:
  /// Reads the pattern of A (square, compressed, column-major). `block` > 1: A's pattern is made of
  /// whole block x block blocks (a vector unknown per vertex), and the ordering is computed on the
  /// graph of the blocks (block^2 times fewer entries; the same fill as a blocked ordering).
  /// `symmetric`: A is symmetric positive definite and is factorised as L L' (half the work and
  /// the storage of the LU); factorize() fails when a pivot is not safely positive.
  /// `ordering` (optional, block units): a fill-reducing order to use instead of computing AMD's,
  /// ordering[k] = the block eliminated k-th; a permutation of 0 .. n/block - 1 (checked).
  void analyze(const Eigen::SparseMatrix<double>& A, int block = 1, bool symmetric = false,
               const std::vector<int>* ordering = nullptr);
  /// The fill-reducing order of the analysis (after postordering), in block units as `ordering`
  /// above (so it can be given back): ordering()[k] = the block eliminated k-th. Empty before
  /// analyze() and after a failed one.
  std::vector<int> ordering() const {
    if (!analyzed()) return {};
    std::vector<int> blocks(perm_.size() / static_cast<size_t>(block_));
    for (size_t k = 0; k < blocks.size(); ++k) blocks[k] = perm_[k * static_cast<size_t>(block_)] / block_;
    return blocks;
  }
  /// A must have the analysed pattern. Returns false (and leaves no factorisation) when a pivot is
  /// not safely positive relative to its row, i.e. the matrix needs a pivoting LU.
  bool factorize(const Eigen::SparseMatrix<double>& A);
  /// Solves A X = B in place (n by k), columns in parallel.
  void solve_in_place(Eigen::MatrixXd& B) const;

  bool analyzed() const { return n_ >= 0; }
  bool factorized() const { return factorized_; }
  /// Moves the factors aside / back (one slot), as SparseLuSolver::stash().
  void stash();
  bool has_stash() const { return !stashed_.empty(); }
  bool unstash();
  void release();
  /// Floating-point operations of one factorisation (from the symbolic structure).
  double flops() const { return flops_; }
  long long factor_entries() const { return static_cast<long long>(values_size_); }

 private:
  struct Node {
    int first_col, n_cols, n_rows;        // columns [first_col, first_col + n_cols), rows in rows_
    long long rows_at, l_at, u_at;        // offsets into rows_ and the factor storage
    int parent, first_descendant;         // -1 for a root; subtree = [first_descendant, self]
    double subtree_flops;
  };
  void factor_node(int s, const double* Ax, std::vector<std::vector<double>>& contribution);
  void factor_range(int first, int last, const double* Ax, std::vector<std::vector<double>>& contribution);
  void factor_subtree(int s, const double* Ax, std::vector<std::vector<double>>& contribution, double grain);

  int n_ = -1;
  int block_ = 1;
  Eigen::Index nnz_ = 0;                  // nonzeros of the analysed A
  std::vector<int> perm_;                 // perm_[k] = original index of permuted index k
  std::vector<Node> nodes_;
  std::vector<int> rows_;                 // per node: its rows (permuted), own columns first
  std::vector<int> children_at_, children_;
  std::vector<long long> assembly_at_;    // per node: range into assembly_src_ / assembly_dst_
  std::vector<int> assembly_src_;         // index into A's value array
  std::vector<int> assembly_dst_;         // offset in the node's front (column-major, n_rows square)
  std::vector<int> relative_;             // per node: its contribution rows' positions in the parent
  std::vector<long long> relative_at_;
  size_t values_size_ = 0;
  using Values = std::vector<double, UninitAllocator<double>>;
  Values values_;                         // L (n_rows x n_cols) and U (n_cols x (n_rows - n_cols)) of every node; L only when symmetric
  Values stashed_;
  double flops_ = 0;
  double pivot_floor_ = 0;
  // One front workspace per thread, kept between factorisations (fresh pages cost more than the
  // arithmetic of small fronts).
  tbb::enumerable_thread_specific<std::vector<double>> fronts_;
  bool factorized_ = false;
  bool contiguous_subtrees_ = true;
  bool symmetric_ = false;
  std::atomic<bool> failed_{false};
};

}  // namespace uvbrush::detail
