#include "uvbrush/assist/reparam.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <atomic>
#include <numbers>
#include <numeric>
#include <random>
#include <string>

#include <Eigen/SparseCholesky>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "uvbrush/errors.h"
#include "uvbrush/param/stretch.h"
#include "parallel.h"
#include "solver/multifrontal_lu.h"

namespace uvbrush {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// (a + c) / 2 of face f = squared L2 stretch, with signed UV area; false when A2 <= eps.
inline bool face_l2sq(const Eigen::Vector3d& q1, const Eigen::Vector3d& q2, const Eigen::Vector3d& q3,
                      const Eigen::Vector2d& p1, const Eigen::Vector2d& p2, const Eigen::Vector2d& p3, double eps,
                      double* l2sq, double* A2) {
  *A2 = ((p2.x() - p1.x()) * (p3.y() - p1.y()) - (p3.x() - p1.x()) * (p2.y() - p1.y())) / 2;
  if (!(*A2 > eps)) return false;
  const double inv = 1 / (2 * *A2);
  const Eigen::Vector3d Ss = (q1 * (p2.y() - p3.y()) + q2 * (p3.y() - p1.y()) + q3 * (p1.y() - p2.y())) * inv;
  const Eigen::Vector3d St = (q1 * (p3.x() - p2.x()) + q2 * (p1.x() - p3.x()) + q3 * (p2.x() - p1.x())) * inv;
  *l2sq = (Ss.squaredNorm() + St.squaredNorm()) / 2;
  return true;
}

double area3(const TriMesh& m, int f) {
  const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
  return 0.5 * (b - a).cross(c - a).norm();
}


// The global phase of the descent: projected Newton steps on Ew over every movable wedge at once.
// The vertex-by-vertex sweeps move information about one ring per pass, so a region that must grow
// by pushing the whole map aside (a head on a 100k-face scan) barely moves in 20 of them (ALGORITHMS.md
// 17.4, README "The descent"). Per face, Ew_f = c (s1^-2 + s2^-2), c = w^2 A3 / 2, with s1 >= s2 the
// singular values of the UV-from-3D Jacobian: an isotropic energy, whose Hessian has the analytic
// eigensystem of Smith, de Goes and Kim (2019). Its twist eigenvalue is always negative and is
// dropped (the projection onto PSD of Teran et al. 2005); the scaling and flip ones are positive.
// The projected Hessians are assembled on the 2n movable coordinates and factorised as L L' (SPD
// after the projection and a small floor; the multifrontal solver's symmetric mode); the step is clipped strictly inside the flip-free set (the
// first root of every triangle's signed UV area along it) and accepted by an Armijo test, so Ew
// falls monotonically and no triangle flips. Frozen wedges (boundary, R_f) are not unknowns: they
// never move. Every sum runs in a fixed order, so the result does not depend on the thread count.
// Small systems with a given elimination order (the Yoshizawa polish's) are factorised by Eigen's
// simplicial Cholesky on the permuted matrix: its analysis is an elimination tree and column
// counts, where the supernodal one costs more than the factorisations below kSimplicialBelow
// unknown vertices (knight, 450: analysis 0.44 -> 0.18 ms; break-even near cow's 2.7k, bunny's
// 3.4k 18 % slower; README "The polish"). Below kAutoDenseRows unknown vertices without a given
// order (a dense LU's systems report none) the natural order serves.
class NewtonPhase {
  static constexpr int kSimplicialBelow = 2000;
  // The upper triangle of a symmetric 6x6 block, row by row: (i, j) and (j, i) share entry kPacked[i][j].
  static constexpr int kPackedEntries = 21;
  static constexpr std::array<std::array<int, 6>, 6> kPacked = [] {
    std::array<std::array<int, 6>, 6> t{};
    int at = 0;
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) t[i][j] = t[j][i] = at++;
    return t;
  }();

 public:
  NewtonPhase(const TriMesh& disk, const Eigen::VectorXd& wA, const Eigen::MatrixX3d& gram,
              const std::vector<int>& start, const std::vector<int>& inc, const std::vector<char>& frozen, double eps,
              const std::vector<int>& elimination_order)
      : disk_(disk), wA_(wA), gram_(gram), start_(start), inc_(inc), eps_(eps), idx_(disk.n_vertices(), -1),
        frame_(disk.n_faces(), 3) {
    for (int v = 0; v < disk.n_vertices(); ++v)
      if (!frozen[v]) idx_[v] = n_++;
    // The given order as unknowns (blocks), kept only when it lists each of them once.
    std::vector<char> seen(static_cast<size_t>(n_), 0);
    for (int v : elimination_order) {
      const int i = v >= 0 && v < disk.n_vertices() ? idx_[v] : -1;
      if (i < 0) continue;
      if (seen[static_cast<size_t>(i)]) break;
      seen[static_cast<size_t>(i)] = 1;
      order_.push_back(i);
    }
    if (static_cast<int>(order_.size()) != n_) order_.clear();
    // Each triangle in its own frame: 3D edges (l1, 0) and (x2, y2), y2 = |e1 x e2| / l1 from the
    // cross product (not the Gram determinant, which cancels on thin faces); 0 marks a face
    // without a frame (zero area or weight: it adds nothing to the Hessian).
    for (int f = 0; f < disk.n_faces(); ++f) {
      const Eigen::Vector3d q1 = disk.V.row(disk.F(f, 0)), e1 = Eigen::Vector3d(disk.V.row(disk.F(f, 1))) - q1,
                            e2 = Eigen::Vector3d(disk.V.row(disk.F(f, 2))) - q1;
      const double l1 = e1.norm(), y2 = l1 > 0 ? e1.cross(e2).norm() / l1 : 0.0;
      if (l1 > 0 && y2 > 0 && wA(f) > 0 && std::isfinite(wA(f))) frame_.row(f) << l1, e1.dot(e2) / l1, y2;
      else frame_.row(f).setZero();
    }
  }
  int unknowns() const { return n_; }
  bool simplicial() const { return simplicial_; }

  // Ew of P, +inf if a triangle is not strictly valid.
  double energy(const Eigen::MatrixX2d& P) {
    const int nf = disk_.n_faces();
    face_value_.resize(nf);
    detail::parallel_for(0, nf, 4096, [&](const tbb::blocked_range<int>& rg) {
      for (int f = rg.begin(); f != rg.end(); ++f) face_value_(f) = face_energy(P, f);
    });
    double E = 0;
    for (int f = 0; f < nf; ++f) E += face_value_(f);
    return E;
  }

  // The Newton direction at P (zero on frozen wedges) and grad . direction; false if the
  // factorisation failed or the direction is no descent.
  bool direction(const Eigen::MatrixX2d& P, Eigen::MatrixX2d& D, double* slope) {
    if (!analysed_) analyse();
    hessians_and_gradients(P);
    double* val = H_.valuePtr();
    const double* fh = face_h_.data();
    // Each 2 x 2 block of H (vertex ia's rows in vertex ib's columns) sums its faces' entries in
    // face order: block_face_ lists them as 9 f + 3 a + b (ia, ib at corners a, b of f).
    const int* outer = H_.outerIndexPtr();
    detail::parallel_for(0, n_, 2048, [&](const tbb::blocked_range<int>& rg) {
      for (int ib = rg.begin(); ib != rg.end(); ++ib)
        for (int q = block_at_[static_cast<size_t>(ib)]; q < block_at_[static_cast<size_t>(ib) + 1]; ++q) {
          double v00 = 0, v10 = 0, v01 = 0, v11 = 0;  // (ca, cb)
          for (int t = block_start_[static_cast<size_t>(q)]; t < block_start_[static_cast<size_t>(q) + 1]; ++t) {
            const int code = block_face_[static_cast<size_t>(t)], f = code / 9, a = code % 9 / 3, b = code % 3;
            const double* h = fh + static_cast<ptrdiff_t>(kPackedEntries) * f;
            v00 += h[kPacked[2 * a][2 * b]], v10 += h[kPacked[2 * a + 1][2 * b]];
            v01 += h[kPacked[2 * a][2 * b + 1]], v11 += h[kPacked[2 * a + 1][2 * b + 1]];
          }
          const int k0 = outer[2 * ib] + 2 * (q - block_at_[static_cast<size_t>(ib)]);
          const int k1 = outer[2 * ib + 1] + 2 * (q - block_at_[static_cast<size_t>(ib)]);
          val[k0] = v00, val[k0 + 1] = v10, val[k1] = v01, val[k1 + 1] = v11;
        }
    });
    // Symmetric Jacobi scaling S H S, S = diag(H)^-1/2: entries grow like w^2 / s^4, so one squeezed
    // triangle can spread the diagonal over 12 orders of magnitude, past the factorisation's
    // relative pivot test; scaled, every diagonal entry is 1. A floor keeps rows whose modes all
    // vanished definite: relative to the median diagonal, so that one squeezed triangle (diagonal
    // ~1e24) does not lift it above the ordinary rows.
    double trace = 0;
    median_.resize(static_cast<size_t>(2 * n_));
    for (int i = 0; i < 2 * n_; ++i) {
      const double d = std::abs(val[hdiag_[static_cast<size_t>(i)]]);
      trace += d, median_[static_cast<size_t>(i)] = d;
    }
    std::nth_element(median_.begin(), median_.begin() + n_, median_.end());
    const double mid = median_[static_cast<size_t>(n_)];
    const double floor = mid > 0 ? 1e-12 * mid : trace > 0 ? 1e-12 * trace / (2 * n_) : 1.0;
    for (int i = 0; i < 2 * n_; ++i) {
      double& h = val[hdiag_[static_cast<size_t>(i)]];
      h = std::max(h, 0.0) + floor;
      scale_[static_cast<size_t>(i)] = 1 / std::sqrt(h);
    }
    detail::parallel_for(0, 2 * n_, 1024, [&](const tbb::blocked_range<int>& rg) {
      for (int j = rg.begin(); j != rg.end(); ++j)
        for (int k = H_.outerIndexPtr()[j]; k < H_.outerIndexPtr()[j + 1]; ++k)
          val[k] *= scale_[static_cast<size_t>(H_.innerIndexPtr()[k])] * scale_[static_cast<size_t>(j)];
    });
    if (!std::isfinite(trace)) return false;
    if (simplicial_) {
      double* pv = Hp_.valuePtr();
      for (size_t q = 0; q < hp_src_.size(); ++q) pv[q] = val[hp_src_[q]];
      llt_.factorize(Hp_);
      if (llt_.info() != Eigen::Success) return false;
    } else if (!lu_.factorize(H_)) {
      return false;
    }
    const int nv = disk_.n_vertices();
    Eigen::MatrixXd x(2 * n_, 1);
    detail::parallel_for(0, nv, 4096, [&](const tbb::blocked_range<int>& rg) {
      for (int v = rg.begin(); v != rg.end(); ++v) {
        if (idx_[v] < 0) continue;
        Eigen::Vector2d g = Eigen::Vector2d::Zero();
        for (int s = start_[v]; s < start_[v + 1]; ++s) {
          const int f = inc_[s];
          const int c = disk_.F(f, 0) == v ? 0 : disk_.F(f, 1) == v ? 1 : 2;
          g += face_g_.row(f).segment<2>(2 * c).transpose();
        }
        x(2 * idx_[v], 0) = -g.x(), x(2 * idx_[v] + 1, 0) = -g.y();
      }
    });
    const Eigen::MatrixXd minus_g = x;
    for (int i = 0; i < 2 * n_; ++i) x(i, 0) *= scale_[static_cast<size_t>(i)];
    if (simplicial_) {
      Eigen::VectorXd xp(2 * n_);
      for (int i = 0; i < 2 * n_; ++i) xp(pos_[static_cast<size_t>(i)]) = x(i, 0);
      xp = llt_.solve(xp);
      if (llt_.info() != Eigen::Success) return false;
      for (int i = 0; i < 2 * n_; ++i) x(i, 0) = xp(pos_[static_cast<size_t>(i)]);
    } else {
      lu_.solve_in_place(x);
    }
    for (int i = 0; i < 2 * n_; ++i) x(i, 0) *= scale_[static_cast<size_t>(i)];
    D.setZero(nv, 2);
    double sl = 0;
    for (int v = 0; v < nv; ++v)
      if (const int i = idx_[v]; i >= 0) {
        D(v, 0) = x(2 * i, 0), D(v, 1) = x(2 * i + 1, 0);
        sl -= minus_g(2 * i, 0) * x(2 * i, 0) + minus_g(2 * i + 1, 0) * x(2 * i + 1, 0);
      }
    *slope = sl;
    return D.allFinite() && sl < 0;
  }

  // The largest t with every triangle's signed area > 0 on [0, t) along D (+inf if none ends).
  double max_step(const Eigen::MatrixX2d& P, const Eigen::MatrixX2d& D) {
    const int nf = disk_.n_faces();
    face_value_.resize(nf);
    detail::parallel_for(0, nf, 4096, [&](const tbb::blocked_range<int>& rg) {
      for (int f = rg.begin(); f != rg.end(); ++f) {
        const int i = disk_.F(f, 0), j = disk_.F(f, 1), k = disk_.F(f, 2);
        const Eigen::Vector2d d1 = P.row(j) - P.row(i), d2 = P.row(k) - P.row(i);
        const Eigen::Vector2d e1 = D.row(j) - D.row(i), e2 = D.row(k) - D.row(i);
        auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); };
        const double c = cross(d1, d2), b = cross(d1, e2) + cross(e1, d2), a = cross(e1, e2);
        double t = kInf;  // smallest positive root of a t^2 + b t + c, c > 0
        if (a == 0) {
          if (b < 0) t = -c / b;
        } else if (const double disc = b * b - 4 * a * c; disc >= 0) {
          const double q = -0.5 * (b + (b >= 0 ? std::sqrt(disc) : -std::sqrt(disc)));
          if (const double r1 = q / a; r1 > 0) t = std::min(t, r1);
          if (q != 0)
            if (const double r2 = c / q; r2 > 0) t = std::min(t, r2);
        }
        face_value_(f) = t;
      }
    });
    return nf ? face_value_.minCoeff() : kInf;
  }

 private:
  double face_energy(const Eigen::MatrixX2d& P, int f) const {
    const Eigen::Vector2d pi = P.row(disk_.F(f, 0)), pj = P.row(disk_.F(f, 1)), pk = P.row(disk_.F(f, 2));
    const double s1 = pj.x() - pi.x(), t1 = pj.y() - pi.y(), s2 = pk.x() - pi.x(), t2 = pk.y() - pi.y();
    const double A2 = (s1 * t2 - s2 * t1) / 2;
    if (!(A2 > eps_)) return kInf;
    const double num = gram_(f, 0) * (t2 * t2 + s2 * s2) - 2 * gram_(f, 1) * (t1 * t2 + s1 * s2) + gram_(f, 2) * (t1 * t1 + s1 * s1);
    return wA_(f) * num / (8 * A2 * A2);
  }

  // The pattern of the 2n x 2n system, each nonzero's face contributions (CSR), the analysis.
  // Vertex i's two unknowns are 2i, 2i+1 and every vertex pair sharing a face gives a whole 2x2
  // block, so both columns of a vertex hold the same rows: two per neighbour, in order.
  void analyse() {
    const int nf = disk_.n_faces();
    // The movable neighbours of each movable vertex (itself included), sorted: CSR nbr_at / nbr.
    std::vector<int> nbr_at(static_cast<size_t>(n_) + 1, 0), nbr, seen_by(static_cast<size_t>(n_), -1);
    nbr.reserve(static_cast<size_t>(7) * n_);
    std::vector<int> vertex_of(static_cast<size_t>(n_));
    for (int v = 0; v < disk_.n_vertices(); ++v)
      if (idx_[v] >= 0) vertex_of[static_cast<size_t>(idx_[v])] = v;
    for (int i = 0; i < n_; ++i) {
      const int v = vertex_of[static_cast<size_t>(i)];
      const size_t first = nbr.size();
      nbr.push_back(i);
      seen_by[static_cast<size_t>(i)] = i;
      for (int q = start_[v]; q < start_[v + 1]; ++q)
        for (int k = 0; k < 3; ++k)
          if (const int j = idx_[disk_.F(inc_[q], k)]; j >= 0 && seen_by[static_cast<size_t>(j)] != i) {
            seen_by[static_cast<size_t>(j)] = i;
            nbr.push_back(j);
          }
      std::sort(nbr.begin() + static_cast<std::ptrdiff_t>(first), nbr.end());
      nbr_at[static_cast<size_t>(i) + 1] = static_cast<int>(nbr.size());
    }
    auto degree = [&](int i) { return nbr_at[static_cast<size_t>(i) + 1] - nbr_at[static_cast<size_t>(i)]; };
    // H's pattern written in place (no triplets, no copies: fresh memory is what costs here).
    H_.resize(2 * n_, 2 * n_);
    H_.resizeNonZeros(4 * nbr_at.back());
    int* outer = H_.outerIndexPtr();
    int* inner = H_.innerIndexPtr();
    outer[0] = 0;
    for (int j = 0; j < 2 * n_; ++j) {
      int at = outer[j];
      for (int q = nbr_at[static_cast<size_t>(j / 2)]; q < nbr_at[static_cast<size_t>(j / 2) + 1]; ++q)
        inner[at++] = 2 * nbr[static_cast<size_t>(q)], inner[at++] = 2 * nbr[static_cast<size_t>(q)] + 1;
      outer[j + 1] = at;
    }
    // Nonzero of (2 ia + ca, 2 ib + cb): column 2 ib + cb, at twice ia's place among ib's neighbours.
    auto slot = [&](int ia, int ca, int ib, int cb) {
      const int* l = nbr.data() + nbr_at[static_cast<size_t>(ib)];
      const int k = static_cast<int>(std::lower_bound(l, l + degree(ib), ia) - l);
      return outer[2 * ib + cb] + 2 * k + ca;
    };
    // Every face f with movable corners a, b adds its 6x6 block's (a, b) part to H's 2 x 2 block
    // (ia, ib): the blocks of column block ib are its neighbours in nbr order (block_at_ = nbr_at),
    // each with its faces (CSR block_start_ / block_face_), listed column block by column block over
    // the faces at its vertex, in face order; ia's place among ib's neighbours read from `place`.
    block_at_ = nbr_at;
    block_start_.assign(nbr.size() + 1, 0);
    std::vector<int> place(static_cast<size_t>(n_), -1);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<int> fill;
      if (pass == 1) {
        std::partial_sum(block_start_.begin(), block_start_.end(), block_start_.begin());
        block_face_.resize(static_cast<size_t>(block_start_.back()));
        fill.assign(block_start_.begin(), block_start_.end() - 1);
      }
      for (int ib = 0; ib < n_; ++ib) {
        for (int q = nbr_at[static_cast<size_t>(ib)]; q < nbr_at[static_cast<size_t>(ib) + 1]; ++q)
          place[static_cast<size_t>(nbr[static_cast<size_t>(q)])] = q;
        const int v = vertex_of[static_cast<size_t>(ib)];
        for (int s = start_[v]; s < start_[v + 1]; ++s) {
          const int f = inc_[s];
          const int b = disk_.F(f, 0) == v ? 0 : disk_.F(f, 1) == v ? 1 : 2;
          for (int a = 0; a < 3; ++a) {
            const int ia = idx_[disk_.F(f, a)];
            if (ia < 0) continue;
            const int q = place[static_cast<size_t>(ia)];
            if (pass == 0) ++block_start_[static_cast<size_t>(q) + 1];
            else block_face_[static_cast<size_t>(fill[static_cast<size_t>(q)]++)] = 9 * f + 3 * a + b;
          }
        }
      }
    }
    hdiag_.resize(static_cast<size_t>(2 * n_));
    for (int i = 0; i < 2 * n_; ++i) hdiag_[static_cast<size_t>(i)] = slot(i / 2, i % 2, i / 2, i % 2);
    // Symmetric positive definite (projected, floored): L L'.
    // Below kAutoDenseRows unknown vertices (a dense LU's size, where no order is reported) the
    // natural order fills little: simplicial too (the cube's 12 faces: a supernodal analysis is
    // most of the map's time).
    if (order_.empty() && n_ < kAutoDenseRows) {
      order_.resize(static_cast<size_t>(n_));
      std::iota(order_.begin(), order_.end(), 0);
    }
    simplicial_ = !order_.empty() && n_ < kSimplicialBelow;
    if (simplicial_) permuted_pattern();
    else lu_.analyze(H_, 2, true, order_.empty() ? nullptr : &order_);
    scale_.resize(static_cast<size_t>(2 * n_));
    face_h_.resize(nf, kPackedEntries);
    face_g_.resize(nf, 6);
    analysed_ = true;
  }

  // The upper triangle of P H P' (P: the given order, each unknown's two coordinates together),
  // Hp_'s value q read from H's hp_src_[q], and its simplicial analysis.
  void permuted_pattern() {
    const int m = 2 * n_;
    pos_.assign(static_cast<size_t>(m), 0);
    std::vector<int> old_of(static_cast<size_t>(m));
    for (int k = 0; k < n_; ++k)
      for (int c = 0; c < 2; ++c) {
        pos_[static_cast<size_t>(2 * order_[static_cast<size_t>(k)] + c)] = 2 * k + c;
        old_of[static_cast<size_t>(2 * k + c)] = 2 * order_[static_cast<size_t>(k)] + c;
      }
    const int* outer = H_.outerIndexPtr();
    const int* inner = H_.innerIndexPtr();
    Hp_.resize(m, m);
    const int nnz = static_cast<int>((H_.nonZeros() + m) / 2);  // H's pattern: symmetric, whole diagonal
    Hp_.resizeNonZeros(nnz);
    int* pouter = Hp_.outerIndexPtr();
    int* pinner = Hp_.innerIndexPtr();
    hp_src_.resize(static_cast<size_t>(nnz));
    std::vector<std::pair<int, int>> column;  // (new row, H's nonzero) of one column
    int at = 0;
    pouter[0] = 0;
    for (int pj = 0; pj < m; ++pj) {
      const int j = old_of[static_cast<size_t>(pj)];
      column.clear();
      for (int k = outer[j]; k < outer[j + 1]; ++k)
        if (const int pi = pos_[static_cast<size_t>(inner[k])]; pi <= pj) column.emplace_back(pi, k);
      std::sort(column.begin(), column.end());
      if (at + static_cast<int>(column.size()) > nnz) throw SolverFailure("descent: the Newton system's pattern is not symmetric");
      for (const auto& [pi, k] : column) pinner[at] = pi, hp_src_[static_cast<size_t>(at)] = k, ++at;
      pouter[pj + 1] = at;
    }
    if (at != nnz) throw SolverFailure("descent: the Newton system's pattern is not symmetric");
    llt_.analyzePattern(Hp_);
  }

  // Per face: the projected 6x6 Hessian and the gradient over its corners (i, j, k).
  void hessians_and_gradients(const Eigen::MatrixX2d& P) {
    const int nf = disk_.n_faces();
    detail::parallel_for(0, nf, 1024, [&](const tbb::blocked_range<int>& rg) {
      for (int f = rg.begin(); f != rg.end(); ++f) {
        const Eigen::Vector2d pi = P.row(disk_.F(f, 0)), pj = P.row(disk_.F(f, 1)), pk = P.row(disk_.F(f, 2));
        const double l1 = frame_(f, 0), x2 = frame_(f, 1), y2 = frame_(f, 2);
        if (!(l1 > 0)) {
          face_h_.row(f).setZero();
          face_g_.row(f).setZero();
          continue;
        }
        // F = [pj - pi, pk - pi] Xi, the UV-from-3D Jacobian in the triangle's frame.
        Eigen::Matrix2d Xi;
        Xi << 1 / l1, -x2 / (l1 * y2), 0, 1 / y2;
        Eigen::Matrix2d Ue;
        Ue << pj - pi, pk - pi;
        const Eigen::Matrix2d F = Ue * Xi;
        // V and s from the symmetric F'F; u_i = F v_i / s_i (F is orientation-preserving).
        const Eigen::Matrix2d FtF = F.transpose() * F;
        const double a = FtF(0, 0), b = FtF(0, 1), d = FtF(1, 1), detF = F.determinant();
        const double disc = std::hypot((a - d) / 2, b);
        const double e1 = (a + d) / 2 + disc, e2 = detF * detF / e1;  // no cancellation on thin faces
        // The eigenvector of e1 from the better conditioned of the two rows of F'F - e1 I.
        const Eigen::Vector2d r1(e1 - d, b), r2(b, e1 - a);
        Eigen::Vector2d v1 = r1.squaredNorm() >= r2.squaredNorm() ? r1 : r2;
        v1 = v1.squaredNorm() > 0 ? v1.normalized() : Eigen::Vector2d(1, 0);  // e1 = e2: any basis
        const Eigen::Vector2d v2(-v1.y(), v1.x());
        const double s1 = std::sqrt(e1), s2 = std::sqrt(e2);
        const Eigen::Vector2d u1 = F * v1 / s1, u2 = F * v2 / s2;
        const double c = wA_(f) / 2;
        // Modes (as 2x2 matrices) and their eigenvalues: scaling u1 v1', u2 v2'; flip.
        const Eigen::Matrix2d mode[3] = {u1 * v1.transpose(), u2 * v2.transpose(),
                                         (u1 * v2.transpose() + u2 * v1.transpose()) / std::sqrt(2.0)};
        const double lambda[3] = {6 / (e1 * e1), 6 / (e2 * e2), 2 * (e1 + s1 * s2 + e2) / (e1 * s1 * e2 * s2)};
        // dF/dp_v = coef_v: F = sum_v p_v coef_v'.
        const Eigen::Vector2d coef[3] = {-(Xi.row(0) + Xi.row(1)).transpose(), Xi.row(0).transpose(), Xi.row(1).transpose()};
        Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
        for (int m = 0; m < 3; ++m) {
          Eigen::Matrix<double, 6, 1> g;
          for (int v = 0; v < 3; ++v) g.segment<2>(2 * v) = mode[m] * coef[v];
          h.noalias() += (c * lambda[m]) * g * g.transpose();
        }
        for (int i = 0; i < 6; ++i)
          for (int j = i; j < 6; ++j) face_h_(f, kPacked[i][j]) = h(i, j);
        // dEw_f/dF = c (-2 s1^-3 u1 v1' - 2 s2^-3 u2 v2'); dEw_f/dp_v = (dEw_f/dF) coef_v.
        const Eigen::Matrix2d dF = -2 * c * (mode[0] / (e1 * s1) + mode[1] / (e2 * s2));
        for (int v = 0; v < 3; ++v) face_g_.row(f).segment<2>(2 * v) = (dF * coef[v]).transpose();
      }
    });
  }

  const TriMesh& disk_;
  const Eigen::VectorXd& wA_;
  const Eigen::MatrixX3d& gram_;
  const std::vector<int>& start_;
  const std::vector<int>& inc_;
  double eps_;
  std::vector<int> idx_;  // wedge -> unknown (-1: frozen)
  std::vector<int> order_;  // the given elimination order as unknowns; empty: AMD
  bool simplicial_ = false;  // Hp_ / llt_ instead of lu_
  std::vector<int> pos_;     // unknown coordinate -> its row in Hp_
  std::vector<int> hp_src_;  // Hp_'s nonzero -> H_'s
  Eigen::SparseMatrix<double> Hp_;
  // Upper: Eigen factors the upper triangle in place (a lower one it would transpose at every factorisation).
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>> llt_;
  int n_ = 0;
  bool analysed_ = false;
  Eigen::SparseMatrix<double> H_;
  std::vector<int> block_at_, block_start_, block_face_, hdiag_;
  std::vector<double> scale_;   // the Jacobi scaling of the last factorisation
  std::vector<double> median_;  // work space of the diagonal's median
  Eigen::MatrixX3d frame_;     // per face (l1, x2, y2); zeros: no frame
  detail::MultifrontalLu lu_;
  Eigen::Matrix<double, Eigen::Dynamic, kPackedEntries, Eigen::RowMajor> face_h_;  // upper triangles, packed
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> face_g_;
  Eigen::VectorXd face_value_;
};

// Runs up to `max_steps` Newton steps on U in place; returns the steps taken. `on_step(k, Ew)`
// after each.
int newton_descent(NewtonPhase& ph, int max_steps, double tolerance, Eigen::MatrixX2d& U,
                   const std::function<void(int, double)>& on_step, bool* failed) {
  *failed = false;
  if (ph.unknowns() == 0 || max_steps <= 0) return 0;
  double E = ph.energy(U);
  if (!std::isfinite(E)) {  // a triangle at or below the validity margin: the sweeps only
    *failed = true;
    return 0;
  }
  Eigen::MatrixX2d D, trial;
  double t_guess = 1;
  int steps = 0;
  for (int it = 0; it < max_steps; ++it) {
    double slope = 0;
    if (!ph.direction(U, D, &slope)) {
      *failed = true;
      break;
    }
    const double t_max = ph.max_step(U, D);
    double t = std::min(t_guess, 0.95 * t_max);
    bool accepted = false;
    for (int tries = 0; tries < 40 && t > 0; ++tries, t *= 0.5) {
      trial = U + t * D;
      double Et = ph.energy(trial);
      if (!(Et <= E + 1e-4 * t * slope)) continue;
      // A first-try success: expand while doubling still lowers Ew (an energy costs far less
      // than a factorisation); then start the next step from twice this one.
      while (tries == 0 && 2 * t < 0.95 * t_max) {
        Eigen::MatrixX2d wider = U + 2 * t * D;
        const double Ew = ph.energy(wider);
        if (!(Ew < Et)) break;
        t *= 2, Et = Ew, trial = std::move(wider);
      }
      t_guess = tries == 0 ? 2 * t : t;
      const bool small = E - Et < tolerance * E;
      U = std::move(trial), E = Et, ++steps, accepted = true;
      if (on_step) on_step(steps, E);
      if (small) return steps;
      break;
    }
    if (!accepted) {
      *failed = true;
      break;
    }
  }
  return steps;
}

}  // namespace

WeightedStretch weighted_stretch(const TriMesh& disk, const Eigen::MatrixX2d& uv, const Eigen::VectorXd& w) {
  require(w.size() == disk.n_faces(), "weighted_stretch", "need one weight per face");
  WeightedStretch r;
  Eigen::VectorXd num = Eigen::VectorXd::Zero(disk.n_vertices()), den = num;
  double sA3 = 0, sA2 = 0, sL = 0;
  bool valid = true;
  for (int f = 0; f < disk.n_faces(); ++f) {
    const int i = disk.F(f, 0), j = disk.F(f, 1), k = disk.F(f, 2);
    double l2sq, A2;
    const double A3 = area3(disk, f);
    const bool ok = face_l2sq(disk.V.row(i), disk.V.row(j), disk.V.row(k), uv.row(i), uv.row(j), uv.row(k), 0.0, &l2sq, &A2);
    const double lw2 = ok ? w(f) * w(f) * l2sq : kInf;
    valid = valid && ok;
    for (int c = 0; c < 3; ++c) num(disk.F(f, c)) += A3 * lw2, den(disk.F(f, c)) += A3;
    sA3 += A3, sA2 += std::abs(A2), sL += A3 * lw2;
  }
  r.vertex.resize(disk.n_vertices());
  for (int v = 0; v < disk.n_vertices(); ++v) r.vertex(v) = den(v) > 0 ? std::sqrt(num(v) / den(v)) : 0.0;
  r.energy = valid ? sL : kInf;
  r.mesh = valid ? std::sqrt(sL / sA3) * std::sqrt(sA2 / sA3) : kInf;
  return r;
}

DescentResult descent_reparameterize(const TriMesh& disk, const Connectivity& conn, const Eigen::MatrixX2d& uv0,
                                     const Eigen::VectorXd& face_weight, const std::vector<Region>& labels,
                                     const DescentOptions& o) {
  const int nf = disk.n_faces(), nv = disk.n_vertices();
  require(uv0.rows() == nv, "descent_reparameterize", "need one UV per disk vertex");
  require(static_cast<int>(labels.size()) == nf && face_weight.size() == nf, "descent_reparameterize",
          "need one label and one weight per face");
  require(o.global_steps >= 0 && o.max_sweeps >= 0, "descent_reparameterize", "step and sweep counts must be >= 0");
  require(o.max_sweeps >= 0 && o.fallback_sweeps >= 0 && o.max_evaluations >= 2, "descent_reparameterize",
          "bad sweep or evaluation count");
  if (count_invalid_faces(disk, uv0) > 0)
    throw InvalidInput("descent_reparameterize: the initial map has flipped or degenerate triangles");
  DescentResult r;
  r.uv = uv0;
  // Per-face constants: w^2 A3, and the vertex-face incidence in CSR form.
  Eigen::VectorXd wA(nf);
  for (int f = 0; f < nf; ++f) wA(f) = face_weight(f) * face_weight(f) * area3(disk, f);
  std::vector<int> start(nv + 1, 0), inc(3 * nf);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++start[disk.F(f, k) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) inc[fill[disk.F(f, k)]++] = f;
  }
  // Frozen: boundary wedges and every wedge of a fixed face.
  std::vector<char> frozen(nv, 0);
  for (int v = 0; v < nv; ++v) frozen[v] = conn.out_halfedge(v) < 0 || conn.is_boundary_vertex(v);
  for (int f = 0; f < nf; ++f)
    if (labels[f] == Region::Fixed) frozen[disk.F(f, 0)] = frozen[disk.F(f, 1)] = frozen[disk.F(f, 2)] = 1;
  r.frozen = static_cast<int>(std::count(frozen.begin(), frozen.end(), 1));
  const double eps = 1e-12 / nf;  // keeps triangles strictly valid (unit-square area per face)

  // Per face, the Gram matrix of its 3D edges e1 = q2 - q1, e2 = q3 - q1: the L2 stretch of a
  // UV triangle needs only these three numbers (|Ss|^2 + |St|^2 expanded), so the line search
  // does 2D arithmetic only (10 sweeps on the 100k-face torus: 0.83 -> 0.55 s).
  Eigen::MatrixX3d gram(nf, 3);
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d q1 = disk.V.row(disk.F(f, 0)), e1 = Eigen::Vector3d(disk.V.row(disk.F(f, 1))) - q1,
                          e2 = Eigen::Vector3d(disk.V.row(disk.F(f, 2))) - q1;
    gram.row(f) << e1.squaredNorm(), e1.dot(e2), e2.squaredNorm();
  }
  Eigen::MatrixX2d& U = r.uv;
  auto local_energy = [&](int v, const Eigen::Vector2d& p) {
    double E = 0;
    for (int s = start[v]; s < start[v + 1]; ++s) {
      const int f = inc[s];
      const int i = disk.F(f, 0), j = disk.F(f, 1), k = disk.F(f, 2);
      const Eigen::Vector2d pi = i == v ? p : Eigen::Vector2d(U.row(i));
      const Eigen::Vector2d pj = j == v ? p : Eigen::Vector2d(U.row(j));
      const Eigen::Vector2d pk = k == v ? p : Eigen::Vector2d(U.row(k));
      const double s1 = pj.x() - pi.x(), t1 = pj.y() - pi.y(), s2 = pk.x() - pi.x(), t2 = pk.y() - pi.y();
      const double A2 = (s1 * t2 - s2 * t1) / 2;
      if (!(A2 > eps)) return kInf;
      // Ss = (e1 t2 - e2 t1) / 2A2, St = (e2 s1 - e1 s2) / 2A2
      const double g11 = gram(f, 0), g12 = gram(f, 1), g22 = gram(f, 2);
      const double num = g11 * (t2 * t2 + s2 * s2) - 2 * g12 * (t1 * t2 + s1 * s2) + g22 * (t1 * t1 + s1 * s1);
      E += wA(f) * num / (8 * A2 * A2);
    }
    return E;
  };
  r.energy_before = weighted_stretch(disk, U, face_weight).energy;
  if (o.global_steps > 0) {
    NewtonPhase newton(disk, wA, gram, start, inc, frozen, eps, o.elimination_order);
    r.global_steps = newton_descent(newton, o.global_steps, o.relative_tolerance, U, o.on_sweep, &r.newton_stopped);
    r.simplicial_newton = newton.simplicial();
  }
  // Newton steps that could not go on (a factorisation or line search failed) hand over to the
  // thesis's sweeps, which need neither.
  const int max_sweeps = r.newton_stopped && o.max_sweeps == 0 ? o.fallback_sweeps : o.max_sweeps;
  WeightedStretch ws = weighted_stretch(disk, U, face_weight);  // of the current U
  double E = ws.energy;
  std::vector<int> order;
  for (int v = 0; v < nv; ++v)
    if (!frozen[v]) order.push_back(v);
  const double phi = (std::sqrt(5.0) - 1) / 2;
  // One vertex's line search; it reads only the UVs of its own faces and writes its own row.
  auto relax = [&](int v, int pass) {
    const Eigen::Vector2d u = U.row(v);
    double d = 0;
    for (int s = start[v]; s < start[v + 1]; ++s)
      for (int k = 0; k < 3; ++k) d = std::max(d, (U.row(disk.F(inc[s], k)) - u.transpose()).norm());
    // The random direction from a counter-based stream of (seed, pass, vertex): the same for any
    // thread count and order (drawn in both modes).
    std::uint64_t z = o.seed * 0x9E3779B97F4A7C15ull ^ (static_cast<std::uint64_t>(pass) << 40) ^ static_cast<std::uint64_t>(v);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const double theta = 2 * std::numbers::pi * (static_cast<double>(z >> 11) * 0x1.0p-53);
    Eigen::Vector2d dir(d * std::cos(theta), d * std::sin(theta));
    const double E0 = local_energy(v, u);
    if (o.gradient_direction) {
      const double h = 1e-4 * d;
      const Eigen::Vector2d ex(h, 0), ey(0, h);
      const double gx = local_energy(v, u + ex) - local_energy(v, u - ex);
      const double gy = local_energy(v, u + ey) - local_energy(v, u - ey);
      const double gn = std::hypot(gx, gy);
      if (std::isfinite(gn) && gn > 0) dir = Eigen::Vector2d(-gx, -gy) * (d / gn);
    }
    double t_max = 1, E_max = local_energy(v, u + dir);
    while (!std::isfinite(E_max) && t_max > std::ldexp(1.0, -30)) t_max /= 2, E_max = local_energy(v, u + t_max * dir);
    if (!std::isfinite(E_max)) return 0;
    double best_t = t_max, best_E = E_max;
    double a = 0, b = t_max;
    double c = b - phi * (b - a), e = a + phi * (b - a);
    double Ec = local_energy(v, u + c * dir), Ee = local_energy(v, u + e * dir);
    int evals = 3;
    auto consider = [&](double t, double Et) {
      if (Et < best_E) best_E = Et, best_t = t;
    };
    consider(c, Ec), consider(e, Ee);
    while (evals < o.max_evaluations && (b - a) > 1e-4 * t_max) {
      if (Ec < Ee) {
        b = e, e = c, Ee = Ec, c = b - phi * (b - a), Ec = local_energy(v, u + c * dir), consider(c, Ec);
      } else {
        a = c, c = e, Ec = Ee, e = a + phi * (b - a), Ee = local_energy(v, u + e * dir), consider(e, Ee);
      }
      ++evals;
    }
    if (!(best_E < E0 * (1 - 1e-12))) return 0;
    U.row(v) = u + best_t * dir;
    return 1;
  };
  std::vector<int> colour(nv, -1);
  std::vector<std::vector<int>> classes;
  std::vector<char> seen;
  for (int pass = 1; pass <= max_sweeps; ++pass) {
    const Eigen::VectorXd& lw = ws.vertex;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return lw(a) > lw(b); });
    // Greedy colouring in that order: vertices of one colour share no face, so each class is
    // relaxed in parallel; the worst-stretched vertices get the first colours (the thesis's
    // "highest Lw(v) first", class by class). Results do not depend on the thread count.
    std::fill(colour.begin(), colour.end(), -1);
    for (auto& cls : classes) cls.clear();
    for (int v : order) {
      seen.assign(classes.size() + 1, 0);
      for (int s = start[v]; s < start[v + 1]; ++s)
        for (int k = 0; k < 3; ++k) {
          const int c = colour[disk.F(inc[s], k)];
          if (c >= 0) seen[static_cast<size_t>(c)] = 1;
        }
      size_t c = 0;
      while (seen[c]) ++c;
      colour[v] = static_cast<int>(c);
      if (c >= classes.size()) classes.resize(c + 1);
      classes[c].push_back(v);
    }
    std::atomic<int> moved{0};
    for (const auto& cls : classes)
      tbb::parallel_for(tbb::blocked_range<size_t>(0, cls.size(), 256), [&](const tbb::blocked_range<size_t>& rg) {
        int m = 0;
        for (size_t i = rg.begin(); i != rg.end(); ++i) m += relax(cls[i], pass);
        moved += m;
      });
    r.moved += moved.load();
    ws = weighted_stretch(disk, U, face_weight);
    const double E_new = ws.energy;
    r.sweeps = pass;
    if (o.on_sweep) o.on_sweep(r.global_steps + pass, E_new);
    const bool small = E - E_new < o.relative_tolerance * E;
    E = E_new;
    if (small) break;
  }
  r.energy_after = E;
  return r;
}

struct SpringReparameterizer::Impl {
  const TriMesh* disk;
  const Connectivity* conn;
  ConvexMapSolver solver;
  Eigen::VectorXd D0, D;
  Eigen::MatrixX2d U0, boundary;
  SpringOptions options;
  std::vector<int> dirichlet;  // boundary loop, then the fixed wedges (rows of `boundary`)
  int iterations = 0, shortened_steps = 0;
  Impl(const TriMesh& d, const Connectivity& c, std::vector<int> fixed_set, LuBackend b)
      : disk(&d), conn(&c), solver(d, c, fixed_set, b), dirichlet(std::move(fixed_set)) {}
};

namespace {

// The boundary loop, then every fixed wedge not on it: the solver's constrained vertices.
std::vector<int> constrained_wedges(const std::vector<int>& loop, const std::vector<int>& fixed, int n_wedges) {
  std::vector<char> on(static_cast<size_t>(n_wedges), 0);
  std::vector<int> out = loop;
  for (int w : loop) on[static_cast<size_t>(w)] = 1;
  for (int w : fixed) {
    require(w >= 0 && w < n_wedges, "SpringReparameterizer", "fixed wedge out of range");
    if (!on[static_cast<size_t>(w)]) on[static_cast<size_t>(w)] = 1, out.push_back(w);
  }
  return out;
}

}  // namespace

SpringReparameterizer::SpringReparameterizer(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                                             const Eigen::VectorXd& weights, const Eigen::MatrixX2d& uv,
                                             const SpringOptions& options, const std::vector<int>& fixed)
    : impl_(std::make_unique<Impl>(disk, conn, constrained_wedges(loop, fixed, disk.n_vertices()), options.backend)) {
  require(weights.size() == conn.n_halfedges(), "SpringReparameterizer", "need one weight per half-edge");
  require(uv.rows() == disk.n_vertices(), "SpringReparameterizer", "need one UV per disk vertex");
  impl_->D0 = weights;
  impl_->U0 = uv;
  impl_->options = options;
  const std::vector<int>& dirichlet = impl_->dirichlet;
  impl_->boundary.resize(static_cast<Eigen::Index>(dirichlet.size()), 2);
  for (size_t i = 0; i < dirichlet.size(); ++i) impl_->boundary.row(static_cast<Eigen::Index>(i)) = uv.row(dirichlet[i]);
}
SpringReparameterizer::~SpringReparameterizer() = default;
SpringReparameterizer::SpringReparameterizer(SpringReparameterizer&&) noexcept = default;
SpringReparameterizer& SpringReparameterizer::operator=(SpringReparameterizer&&) noexcept = default;
int SpringReparameterizer::last_iterations() const { return impl_->iterations; }
int SpringReparameterizer::last_shortened_steps() const { return impl_->shortened_steps; }

namespace {
constexpr double kBlowUp = 2.0;  // with fixed rounds, a round that more than doubles Lw(M) ends the run
}  // namespace

Eigen::MatrixX2d SpringReparameterizer::run(const Eigen::VectorXd& w, int rounds) {
  Impl& m = *impl_;
  m.iterations = 0;
  m.shortened_steps = 0;
  if ((w.array() == 1.0).all()) return m.U0;  // empty R_a: continuing Yoshizawa would undo its stop
  Eigen::MatrixX2d U = m.U0;
  const int K = rounds > 0 ? std::min(rounds, m.options.max_iterations) : m.options.max_iterations;
  if (K > 1) m.D = m.D0;  // the live preview (one step) never needs the running constants
  WeightedStretch current = weighted_stretch(*m.disk, U, w);
  Eigen::VectorXd trial(m.D0.size());
  for (int k = 1; k <= K; ++k) {
    // eq. 3.6: D_ij /= Lw(v_j)^eta, the weighted vertex stretch of the current map
    const Eigen::VectorXd& lw = current.vertex;
    const Eigen::VectorXd& D = k == 1 ? m.D0 : m.D;
    const double eta = m.options.eta;
    detail::parallel_for(0, m.conn->n_halfedges(), 16384, [&](const tbb::blocked_range<int>& rg) {
      for (int h = rg.begin(); h != rg.end(); ++h) {
        const double l = lw(m.conn->to(h));
        trial(h) = D(h) == 0 ? 0.0 : D(h) / (eta == 1.0 ? l : eta == 0.5 ? std::sqrt(l) : std::pow(l, eta));
      }
    });
    Eigen::MatrixX2d U2 = m.solver.solve(trial, m.boundary);
    const int shortened_before = m.shortened_steps;
    if (const int bad = count_invalid_faces(*m.disk, U2); bad > 0) {
      // Constrained R_f wedges (not a convex boundary) can fold a triangle next to R_f: take the
      // longest step towards the solve that keeps every triangle (the current map is valid, and
      // both keep R_f and the boundary exactly), halving down to 1/1024 of it.
      bool found = false;
      for (double t = 0.5; t >= 1.0 / 1024 && !found; t *= 0.5) {
        Eigen::MatrixX2d Ub = U + t * (U2 - U);
        for (Eigen::Index i = 0; i < m.boundary.rows(); ++i) Ub.row(m.dirichlet[static_cast<size_t>(i)]) = U.row(m.dirichlet[static_cast<size_t>(i)]);
        if (count_invalid_faces(*m.disk, Ub) == 0) U2 = std::move(Ub), found = true;
      }
      if (!found)
        throw SolverFailure("spring re-solve: " + std::to_string(bad) +
                            " flipped triangle(s): the fixed region's constraints fold the map");
      ++m.shortened_steps;
    }
    if (K == 1) {  // one round (the live preview, or a search after a one-round first solve) is always taken
      U = std::move(U2);
      m.iterations = k;
      break;
    }
    WeightedStretch next = weighted_stretch(*m.disk, U2, w);
    // A rise keeps the previous map; with the rounds fixed only a blow-up does (a slight rise must
    // not make the map jump with the weights), or a large strength returns a degenerate map.
    if (k > 1 && !(next.mesh < (rounds <= 0 ? 1.0 : kBlowUp) * current.mesh)) break;
    // A shortened step is no sign of convergence: the next solve starts from a better map.
    const bool small_gain = rounds <= 0 && !(next.mesh < current.mesh * (1 - m.options.relative_tolerance)) &&
                            shortened_before == m.shortened_steps;
    U = std::move(U2), current = std::move(next), m.D = trial;
    m.iterations = k;
    if (small_gain) break;  // the next round would not pay (measured), so it is not solved
  }
  return U;
}

RegionReport region_report(const TriMesh& mesh, const Eigen::MatrixX3i& F_uv, const Eigen::MatrixX2d& before,
                           const Eigen::MatrixX2d& after, const std::vector<Region>& labels, Region which) {
  RegionReport r;
  auto sums = [&](const Eigen::MatrixX2d& uv, double* region_uv, double* total_uv) {
    *region_uv = *total_uv = 0;
    for (int f = 0; f < mesh.n_faces(); ++f) {
      const Eigen::Vector2d a = uv.row(F_uv(f, 0)), b = uv.row(F_uv(f, 1)), c = uv.row(F_uv(f, 2));
      const double A2 = std::abs((b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y())) / 2;
      *total_uv += A2;
      if (labels[f] == which) *region_uv += A2;
    }
  };
  double region3 = 0, total3 = 0, sL = 0;
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const double A3 = area3(mesh, f);
    total3 += A3;
    if (labels[f] != which) continue;
    ++r.faces;
    region3 += A3;
    double l2sq, A2;
    const int i = mesh.F(f, 0), j = mesh.F(f, 1), k = mesh.F(f, 2);
    if (face_l2sq(mesh.V.row(i), mesh.V.row(j), mesh.V.row(k), after.row(F_uv(f, 0)), after.row(F_uv(f, 1)),
                  after.row(F_uv(f, 2)), 0.0, &l2sq, &A2))
      sL += A3 * l2sq;
    else
      sL = kInf;
    for (int c = 0; c < 3; ++c) r.max_uv_change = std::max(r.max_uv_change, (after.row(F_uv(f, c)) - before.row(F_uv(f, c))).norm());
  }
  if (r.faces == 0) return r;
  double ru, tu;
  sums(before, &ru, &tu);
  r.density_before = (ru / tu) / (region3 / total3);
  sums(after, &ru, &tu);
  r.density_after = (ru / tu) / (region3 / total3);
  // Region L2 with the global area normalisation, so it is comparable with L2(M).
  r.l2_stretch = std::sqrt(sL / region3) * std::sqrt(tu / total3);
  return r;
}

}  // namespace uvbrush
