// The sparse LU backends on the systems uvbrush solves (convex-combination M-matrices) and on
// matrices the multifrontal LU must hand to a pivoting LU.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>
#include <vector>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/solver/sparse_lu.h"
#include "solver/multifrontal_lu.h"

#include <Eigen/SparseCholesky>

using namespace uvbrush;

namespace {

// The Floater-weight system of a noisy torus cut open along two loops would need the cut; a
// subdivided grid with random positive, non-symmetric weights is the same kind of matrix: rows
// sum_j w_ij (u_i - u_j) = 0, normalised, boundary moved to the right-hand side.
Eigen::SparseMatrix<double> convex_system(int n, unsigned seed) {
  const TriMesh grid = generate_grid(n);
  const Connectivity conn(grid.F, grid.n_vertices());
  std::vector<int> row(static_cast<size_t>(grid.n_vertices()), -1);
  int rows = 0;
  for (int v = 0; v < grid.n_vertices(); ++v)
    if (!conn.is_boundary_vertex(v)) row[static_cast<size_t>(v)] = rows++;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> w(0.05, 3.0);
  std::vector<Eigen::Triplet<double>> t;
  for (int v = 0; v < grid.n_vertices(); ++v) {
    if (row[static_cast<size_t>(v)] < 0) continue;
    std::vector<std::pair<int, double>> nb;
    double sum = 0;
    for (int h : conn.outgoing(v)) nb.emplace_back(conn.to(h), w(rng)), sum += nb.back().second;
    t.emplace_back(row[static_cast<size_t>(v)], row[static_cast<size_t>(v)], 1.0);
    for (auto [u, wu] : nb)
      if (row[static_cast<size_t>(u)] >= 0) t.emplace_back(row[static_cast<size_t>(v)], row[static_cast<size_t>(u)], -wu / sum);
  }
  Eigen::SparseMatrix<double> A(rows, rows);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  return A;
}

double relative_residual(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& X, const Eigen::MatrixXd& B) {
  return (A * X - B).cwiseAbs().maxCoeff() / B.cwiseAbs().maxCoeff();
}

}  // namespace

TEST(Solver, MultifrontalAgreesWithUmfpackOnConvexSystems) {
  for (int n : {5, 30, 140}) {  // 9, 784 and 19k unknowns: one front, a few, a deep tree
    const Eigen::SparseMatrix<double> A = convex_system(n, 7u + static_cast<unsigned>(n));
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), 2);
    SparseLuSolver mf(LuBackend::Multifrontal), umf(LuBackend::Umfpack);
    mf.factorize(A);
    umf.factorize(A);
    const Eigen::MatrixXd X = mf.solve(B), Y = umf.solve(B);
    EXPECT_EQ(mf.n_fallbacks(), 0) << "an M-matrix needs no pivoting";
    EXPECT_LT(relative_residual(A, X, B), 1e-13) << n;
    EXPECT_LT((X - Y).cwiseAbs().maxCoeff(), 1e-10 * Y.cwiseAbs().maxCoeff()) << n;
    // New values on the same pattern: refactorised, not reanalysed.
    Eigen::SparseMatrix<double> A2 = A;
    for (Eigen::Index p = 0; p < A2.nonZeros(); ++p)
      if (A2.valuePtr()[p] < 0) A2.valuePtr()[p] *= 0.5;
    mf.factorize(A2);
    EXPECT_LT(relative_residual(A2, mf.solve(B), B), 1e-13) << n;
  }
}

// Two charts' systems in one matrix: the elimination tree is a forest (two roots).
TEST(Solver, MultifrontalSolvesBlockDiagonalSystems) {
  const Eigen::SparseMatrix<double> P = convex_system(30, 2u), Q = convex_system(90, 4u);
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < P.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(P, j); it; ++it) t.emplace_back(static_cast<int>(it.row()), j, it.value());
  const int o = static_cast<int>(P.rows());
  for (int j = 0; j < Q.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Q, j); it; ++it) t.emplace_back(o + static_cast<int>(it.row()), o + j, it.value());
  Eigen::SparseMatrix<double> A(P.rows() + Q.rows(), P.rows() + Q.rows());
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), 2);
  SparseLuSolver s(LuBackend::Multifrontal);
  s.factorize(A);
  EXPECT_EQ(s.n_fallbacks(), 0);
  EXPECT_LT(relative_residual(A, s.solve(B), B), 1e-13);
}

TEST(Solver, MultifrontalIsBitIdenticalOnOneAndAllThreads) {
  const Eigen::SparseMatrix<double> A = convex_system(160, 3u);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), 2);
  Eigen::MatrixXd serial, parallel;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    SparseLuSolver s(LuBackend::Multifrontal);
    s.factorize(A);
    serial = s.solve(B);
  }
  SparseLuSolver s(LuBackend::Multifrontal);
  s.factorize(A);
  parallel = s.solve(B);
  EXPECT_TRUE(serial == parallel);
}

TEST(Solver, MultifrontalHandsUnsafePivotsToUmfpackAndReportsSingularity) {
  // A zero diagonal (a permuted identity on top of a convex system): elimination without pivoting
  // breaks down at once, so this factorisation is UMFPACK's, with the same answer contract.
  const Eigen::SparseMatrix<double> C = convex_system(30, 11u);
  const int n = static_cast<int>(C.rows());
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < C.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(C, j); it; ++it)
      t.emplace_back(static_cast<int>(it.row()), j, it.row() == j ? 0.0 : it.value());
  for (int i = 0; i + 1 < n; i += 2) t.emplace_back(i, i + 1, 2.0), t.emplace_back(i + 1, i, 2.0);
  for (int i = 0; i < n; ++i) t.emplace_back(i, i, 0.0);  // explicit zeros: in the pattern
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 2);
  SparseLuSolver s(LuBackend::Multifrontal);
  s.factorize(A);
  EXPECT_EQ(s.n_fallbacks(), 1);
  EXPECT_LT(relative_residual(A, s.solve(B), B), 1e-10);
  // Back on an M-matrix with the same pattern: multifrontal again.
  Eigen::SparseMatrix<double> M = A;
  for (int j = 0; j < M.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(M, j); it; ++it) it.valueRef() = it.row() == j ? 10.0 : -std::abs(it.value());
  s.factorize(M);
  EXPECT_EQ(s.n_fallbacks(), 1);
  EXPECT_LT(relative_residual(M, s.solve(B), B), 1e-13);
  // A singular matrix is refused by both.
  Eigen::SparseMatrix<double> Z = A;
  Z.coeffs().setZero();
  EXPECT_THROW(s.factorize(Z), SolverFailure);
  EXPECT_THROW(s.solve(B), SolverFailure);
}

// KLU refactors with its first factorisation's pivots while they stay stable; a system of the same
// pattern whose diagonal vanishes needs other pivots: refused by the growth test, factored anew.
TEST(Solver, KluRefactorsAndFallsBackToPivotingWhenThePivotsGrow) {
  const Eigen::SparseMatrix<double> C = convex_system(20, 5u);
  const int n = static_cast<int>(C.rows());
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < C.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(C, j); it; ++it) t.emplace_back(static_cast<int>(it.row()), j, it.value());
  for (int i = 0; i + 1 < n; i += 2) t.emplace_back(i, i + 1, 0.0), t.emplace_back(i + 1, i, 0.0);
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 2);
  SparseLuSolver s(LuBackend::Klu);
  s.analyze(A);
  s.factorize(A);
  EXPECT_LT(relative_residual(A, s.solve(B), B), 1e-13);
  EXPECT_EQ(static_cast<int>(s.ordering().size()), n) << "KLU reports its column order";
  // New values, same pattern: refactored, as exact.
  Eigen::SparseMatrix<double> A2 = A;
  for (Eigen::Index k = 0; k < A2.nonZeros(); ++k) A2.valuePtr()[k] *= 1.0 + 0.3 * std::sin(static_cast<double>(k));
  EXPECT_EQ(s.n_refactorizations(), 0) << "the first factorisation pivots";
  s.factorize(A2);
  EXPECT_LT(relative_residual(A2, s.solve(B), B), 1e-12);
  EXPECT_EQ(s.n_refactorizations(), 1) << "the same pattern, stable pivots: refactored";
  // A tiny diagonal on every pair, 2 x 2 blocks [1e-11 2; 2 1e-11] there: the old pivots grow by
  // 1e11 (refused by the growth test), and with zeros they break down (refused by KLU).
  Eigen::SparseMatrix<double> P = A;
  for (int j = 0; j < P.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(P, j); it; ++it) {
      const int i = static_cast<int>(it.row());
      const bool pair = (i ^ 1) == j && std::max(i, j) < n - (n % 2);
      it.valueRef() = i == j && j < n - (n % 2) ? 1e-11 : pair ? 2.0 : it.value() * 0.01;
    }
  s.factorize(P);
  EXPECT_LT(relative_residual(P, s.solve(B), B), 1e-12);
  EXPECT_EQ(s.n_refactorizations(), 1) << "the growth test refused the old pivots";
  s.factorize(A);
  for (int j = 0; j < P.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(P, j); it; ++it)
      if (it.row() == j) it.valueRef() = 0.0;
  s.factorize(P);
  EXPECT_LT(relative_residual(P, s.solve(B), B), 1e-12);
  // And back: the M-matrix again.
  s.factorize(A);
  EXPECT_LT(relative_residual(A, s.solve(B), B), 1e-13);
}

TEST(Solver, MultifrontalStashKeepsTheFactors) {
  const Eigen::SparseMatrix<double> A = convex_system(40, 5u);
  Eigen::SparseMatrix<double> A2 = A;
  A2.coeffs() *= 2.0;  // the same solution: rows scaled
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), 1);
  SparseLuSolver s(LuBackend::Multifrontal);
  s.factorize(A);
  const Eigen::MatrixXd X = s.solve(B);
  ASSERT_TRUE(s.stash());
  EXPECT_TRUE(s.has_stash());
  EXPECT_THROW(s.solve(B), SolverFailure);
  s.factorize(A2);
  EXPECT_LT((s.solve(B) - X / 2).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_TRUE(s.unstash(A));
  EXPECT_TRUE(s.solve(B) == X);
  EXPECT_FALSE(s.has_stash());
}

// The symmetric (L L') mode with the ordering on 2x2 vertex blocks, as the descent's Newton steps
// use it: a 2-per-vertex SPD system on a mesh's vertex graph solves as Eigen's LDL' does, and an
// indefinite one is refused rather than solved wrongly.
TEST(Solver, MultifrontalSymmetricBlockModeSolvesSpdSystems) {
  const TriMesh m = generate_shape("torus", 24);
  const Connectivity c(m.F, m.n_vertices());
  const int n = m.n_vertices();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Triplet<double>> t;
  for (int f = 0; f < m.n_faces(); ++f) {  // a random PSD 6x6 block per face: G G'
    Eigen::Matrix<double, 6, 6> G;
    for (int i = 0; i < 36; ++i) G(i) = u(rng);
    const Eigen::Matrix<double, 6, 6> h = G * G.transpose();
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < 6; ++b) t.emplace_back(2 * m.F(f, a / 2) + a % 2, 2 * m.F(f, b / 2) + b % 2, h(a, b));
  }
  for (int i = 0; i < 2 * n; ++i) t.emplace_back(i, i, 0.1);
  Eigen::SparseMatrix<double> A(2 * n, 2 * n);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  detail::MultifrontalLu lu;
  lu.analyze(A, 2, true);
  ASSERT_TRUE(lu.factorize(A));
  Eigen::MatrixXd b = Eigen::MatrixXd::Random(2 * n, 2), x = b;
  lu.solve_in_place(x);
  EXPECT_LT((A * x - b).norm() / b.norm(), 1e-10);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  EXPECT_LT((x - ldlt.solve(b)).norm() / x.norm(), 1e-8);
  detail::MultifrontalLu full;  // the same matrix through the LU of the scalar pattern
  full.analyze(A);
  ASSERT_TRUE(full.factorize(A));
  EXPECT_LT(lu.factor_entries(), full.factor_entries());  // no U
  Eigen::SparseMatrix<double> B = A;
  B.coeffRef(0, 0) = -1;  // indefinite
  EXPECT_FALSE(lu.factorize(B));
  EXPECT_FALSE(lu.factorized());
  EXPECT_THROW(lu.analyze(Eigen::SparseMatrix<double>(5, 5), 2, true), InvalidInput);
}

TEST(Solver, AutoPicksByRowCount) {
  SparseLuSolver small, large;
  small.analyze(convex_system(20, 1u));  // 324 unknowns
  large.analyze(convex_system(60, 1u));  // 3364 unknowns
  EXPECT_EQ(small.backend(), LuBackend::Klu);
  EXPECT_EQ(large.backend(), LuBackend::Multifrontal);
  EXPECT_EQ(parse_lu_backend("multifrontal"), LuBackend::Multifrontal);
  EXPECT_STREQ(to_string(LuBackend::Multifrontal), "multifrontal");
}

// A given elimination order replaces AMD's: the analysis's own order gives the same fill and the
// same solution, an order restricted to a principal submatrix (rows taken out, as a cut's path
// takes vertices out of a disk's system) makes no more fill than the full order did, and an
// order that is not a permutation is refused.
TEST(Solver, MultifrontalTakesAGivenOrdering) {
  const Eigen::SparseMatrix<double> A = convex_system(120, 5u);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), 2);
  detail::MultifrontalLu amd;
  amd.analyze(A);
  ASSERT_TRUE(amd.factorize(A));
  const std::vector<int> order = amd.ordering();
  ASSERT_EQ(static_cast<Eigen::Index>(order.size()), A.rows());
  std::vector<char> seen(order.size(), 0);
  for (int k : order) {
    ASSERT_TRUE(k >= 0 && k < A.rows() && !seen[static_cast<size_t>(k)]);
    seen[static_cast<size_t>(k)] = 1;
  }
  // AMD's own (postordered) order given back: the same analysis, the same factors to the bit.
  detail::MultifrontalLu given;
  given.analyze(A, 1, false, &order);
  ASSERT_TRUE(given.factorize(A));
  EXPECT_EQ(given.factor_entries(), amd.factor_entries());
  EXPECT_EQ(given.ordering(), order);
  Eigen::MatrixXd X = B, Y = B;
  amd.solve_in_place(X);
  given.solve_in_place(Y);
  EXPECT_LT(relative_residual(A, Y, B), 1e-13);
  EXPECT_TRUE(X == Y);
  // A poor order (the grid's natural one) is used, not replaced: far more fill, the same solution.
  std::vector<int> natural(static_cast<size_t>(A.rows()));
  for (int k = 0; k < A.rows(); ++k) natural[static_cast<size_t>(k)] = k;
  detail::MultifrontalLu banded;
  banded.analyze(A, 1, false, &natural);
  ASSERT_TRUE(banded.factorize(A));
  EXPECT_GT(banded.factor_entries(), 2 * amd.factor_entries());
  Eigen::MatrixXd Z = B;
  banded.solve_in_place(Z);
  EXPECT_LT(relative_residual(A, Z, B), 1e-13);

  // Every third row of the middle band out: the kept rows' submatrix, ordered as before.
  std::vector<int> keep_index(static_cast<size_t>(A.rows()), -1);
  int kept = 0;
  for (int r = 0; r < A.rows(); ++r)
    if (!(r > A.rows() / 3 && r < 2 * A.rows() / 3 && r % 3 == 0)) keep_index[static_cast<size_t>(r)] = kept++;
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < A.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, j); it; ++it)
      if (keep_index[static_cast<size_t>(it.row())] >= 0 && keep_index[static_cast<size_t>(j)] >= 0)
        t.emplace_back(keep_index[static_cast<size_t>(it.row())], keep_index[static_cast<size_t>(j)], it.value());
  Eigen::SparseMatrix<double> S(kept, kept);
  S.setFromTriplets(t.begin(), t.end());
  S.makeCompressed();
  std::vector<int> restricted;
  for (int r : order)
    if (keep_index[static_cast<size_t>(r)] >= 0) restricted.push_back(keep_index[static_cast<size_t>(r)]);
  SparseLuSolver sub(LuBackend::Multifrontal);
  sub.analyze(S, &restricted);
  sub.factorize(S);
  const Eigen::MatrixXd BS = Eigen::MatrixXd::Random(kept, 2);
  EXPECT_LT(relative_residual(S, sub.solve(BS), BS), 1e-13);
  detail::MultifrontalLu sub_mf;
  sub_mf.analyze(S, 1, false, &restricted);
  EXPECT_LE(sub_mf.factor_entries(), amd.factor_entries());
  EXPECT_EQ(sub.ordering().size(), static_cast<size_t>(kept));

  std::vector<int> bad = order;
  bad[1] = bad[0];
  detail::MultifrontalLu refused;
  EXPECT_THROW(refused.analyze(A, 1, false, &bad), InvalidInput);
  bad.pop_back();
  EXPECT_THROW(refused.analyze(A, 1, false, &bad), InvalidInput);
}

// ConvexMapSolver with a vertex order: the same map as with its own; vertex_order() lists every
// interior vertex once; an order missing a row is ignored rather than trusted.
TEST(Solver, ConvexMapSolverReusesAVertexOrder) {
  const TriMesh grid = generate_grid(60);
  const Connectivity conn(grid.F, grid.n_vertices());
  const std::vector<int>& loop = conn.boundary_loops()[0];
  Eigen::MatrixX2d buv(static_cast<Eigen::Index>(loop.size()), 2);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double a = 2 * 3.141592653589793 * static_cast<double>(i) / static_cast<double>(loop.size());
    buv.row(static_cast<Eigen::Index>(i)) << 0.5 + 0.5 * std::cos(a), 0.5 + 0.5 * std::sin(a);
  }
  const Eigen::VectorXd w = convex_weights(grid, conn, WeightKind::MeanValue);
  ConvexMapSolver own(grid, conn, loop, LuBackend::Multifrontal);
  const std::vector<int> order = own.vertex_order();
  int interior = 0;
  for (int v = 0; v < grid.n_vertices(); ++v) interior += !conn.is_boundary_vertex(v);
  EXPECT_EQ(static_cast<int>(order.size()), interior);
  std::vector<int> with_loop = loop;  // boundary vertices in the list are skipped
  with_loop.insert(with_loop.end(), order.begin(), order.end());
  ConvexMapSolver reused(grid, conn, loop, LuBackend::Multifrontal, &with_loop);
  const Eigen::MatrixX2d a = own.solve(w, buv), b = reused.solve(w, buv);
  EXPECT_TRUE(a == b) << "its own order given back: the same analysis and map";
  EXPECT_EQ(reused.vertex_order(), order);
  // Another order is used as given: the natural one's analysis reports its own (postordered)
  // order, not AMD's, and that order given back is kept as it is.
  std::vector<int> natural;
  for (int v = 0; v < grid.n_vertices(); ++v) natural.push_back(v);
  ConvexMapSolver nat(grid, conn, loop, LuBackend::Multifrontal, &natural);
  EXPECT_NE(nat.vertex_order(), order);
  const std::vector<int> nat_order = nat.vertex_order();
  ConvexMapSolver again(grid, conn, loop, LuBackend::Multifrontal, &nat_order);
  EXPECT_EQ(again.vertex_order(), nat_order);
  EXPECT_LT((again.solve(w, buv) - a).cwiseAbs().maxCoeff(), 1e-12);
  std::vector<int> short_order(order.begin() + 1, order.end());
  ConvexMapSolver ignored(grid, conn, loop, LuBackend::Multifrontal, &short_order);
  EXPECT_LT((ignored.solve(w, buv) - a).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(ignored.vertex_order().size(), order.size());
}
