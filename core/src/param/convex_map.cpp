#include "uvbrush/param/convex_map.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "uvbrush/errors.h"
#include "parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace uvbrush {

WeightKind parse_weight_kind(const std::string& name) {
  if (name == "tutte") return WeightKind::Tutte;
  if (name == "floater") return WeightKind::Floater;
  if (name == "meanvalue") return WeightKind::MeanValue;
  throw InvalidInput("weights: unknown kind '" + name + "' (expected tutte, floater or meanvalue)");
}

const char* to_string(WeightKind k) {
  switch (k) {
    case WeightKind::Tutte: return "tutte";
    case WeightKind::Floater: return "floater";
    case WeightKind::MeanValue: return "meanvalue";
  }
  return "?";
}

namespace {

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Mean value weights of one interior vertex: spokes d_k in CCW order (Floater 2003).
void mean_value_ring(const std::vector<Eigen::Vector3d>& d, double* w) {
  const size_t n = d.size();
  // w[k] holds tan(alpha_k / 2) until its turn (no work array: this runs once per vertex). The
  // half-angle identities (tan(a/2) = |a x b| / (|a||b| + a.b), no atan2 nor tan) were 5 % faster
  // on small maps but not kept: their last bits moved the 1.38M-face armadillo's augmentation,
  // whose first circle map (L2 1.5e5) picks paths by round-off, to another cut (L2 1.535 -> 1.621).
  for (size_t k = 0; k < n; ++k) w[k] = std::tan(angle_between(d[k], d[(k + 1) % n]) / 2);
  double prev = w[n - 1];
  for (size_t k = 0; k < n; ++k) {
    const double t = w[k];
    w[k] = (prev + t) / d[k].norm();
    prev = t;
  }
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Shape-preserving weights of one interior vertex (Floater 1997): geodesic polar map of the
// ring, then average over l of the barycentric coordinates of the origin in the triangle
// (p_l, p_r, p_{r+1}) that the ray from p_l through the origin crosses. Returns false when the
// ring is too degenerate for the construction.
bool floater_ring(const std::vector<Eigen::Vector3d>& d, double* w) {
  const size_t n = d.size();
  std::vector<double> theta(n);
  double total = 0;
  for (size_t k = 0; k < n; ++k) total += theta[k] = angle_between(d[k], d[(k + 1) % n]);
  if (!(total > 0)) return false;
  std::vector<Eigen::Vector2d> p(n);
  double phi = 0;
  for (size_t k = 0; k < n; ++k) {
    const double r = d[k].norm();
    p[k] = Eigen::Vector2d(r * std::cos(phi), r * std::sin(phi));
    phi += 2 * std::numbers::pi * theta[k] / total;
  }
  std::fill(w, w + n, 0.0);
  for (size_t l = 0; l < n; ++l) {
    bool found = false;
    double best_min = -1e300;
    double mu_l = 0, mu_r = 0, mu_r1 = 0;
    size_t best_r = 0;
    for (size_t r = 0; r < n; ++r) {
      const size_t r1 = (r + 1) % n;
      if (r == l || r1 == l) continue;
      // Barycentric coordinates of the origin in (p_l, p_r, p_r1).
      const double area = cross2(p[r] - p[l], p[r1] - p[l]);
      if (std::abs(area) < 1e-300) continue;
      const double a = cross2(p[r], p[r1]) / area;    // weight of p_l
      const double b = cross2(p[r1], p[l]) / area;    // weight of p_r
      const double c = cross2(p[l], p[r]) / area;     // weight of p_r1
      const double mn = std::min({a, b, c});
      if (mn > best_min) {
        best_min = mn;
        mu_l = a, mu_r = b, mu_r1 = c, best_r = r;
        found = true;
      }
    }
    if (!found || best_min < -1e-9) return false;
    w[l] += std::max(0.0, mu_l);
    w[best_r] += std::max(0.0, mu_r);
    w[(best_r + 1) % n] += std::max(0.0, mu_r1);
  }
  for (size_t k = 0; k < n; ++k) {
    w[k] /= static_cast<double>(n);
    if (!(w[k] > 0)) return false;  // a zero weight would break strict positivity
  }
  return true;
}

}  // namespace

Eigen::VectorXd convex_weights(const TriMesh& disk, const Connectivity& conn, WeightKind kind) {
  Eigen::VectorXd w = Eigen::VectorXd::Zero(conn.n_halfedges());
  // Each vertex writes only its own outgoing half-edges: the rings run in parallel.
  detail::parallel_for(0, conn.n_vertices(), 4096, [&](const tbb::blocked_range<int>& range) {
    std::vector<int> out;
    std::vector<Eigen::Vector3d> spokes;
    std::vector<double> ring;
    for (int v = range.begin(); v < range.end(); ++v) {
      if (conn.out_halfedge(v) < 0 || conn.is_boundary_vertex(v)) continue;
      conn.outgoing(v, out);
      spokes.resize(out.size());
      ring.resize(out.size());
      for (size_t k = 0; k < out.size(); ++k)
        spokes[k] = disk.V.row(conn.to(out[k])) - disk.V.row(v);
      switch (kind) {
        case WeightKind::Tutte: std::fill(ring.begin(), ring.end(), 1.0); break;
        case WeightKind::MeanValue: mean_value_ring(spokes, ring.data()); break;
        case WeightKind::Floater:
          // Degenerate rings (nearly flat fans folded onto themselves) fall back to mean value,
          // which is positive for any ring with non-zero angles.
          if (!floater_ring(spokes, ring.data())) mean_value_ring(spokes, ring.data());
          break;
      }
      for (size_t k = 0; k < out.size(); ++k) w(out[k]) = ring[k];
    }
  });
  return w;
}

Eigen::VectorXd reproducing_weights(const TriMesh& disk, const Connectivity& conn, const Eigen::MatrixX2d& uv) {
  require(uv.rows() == disk.n_vertices(), "reproducing_weights", "need one UV per disk vertex");
  // Mean value weights of the UV rings, in the plane, by the half-angle identities for the angle a
  // between spokes d, e: tan(a/2) = |d x e| / (|d||e| + d.e) up to a right angle and
  // (|d||e| - d.e) / |d x e| beyond it, so neither subtracts nearly equal numbers (no atan2 nor
  // tan; within 1e-13 of atan2's on angles pi - 1e-3, 1e-11 at pi - 1e-5); a straight angle (no
  // cross product) keeps atan2's tan(a/2). This is not convex_weights(): the 3D start weights
  // keep atan2 (README "Tried and not kept").
  Eigen::VectorXd w = Eigen::VectorXd::Zero(conn.n_halfedges());
  detail::parallel_for(0, conn.n_vertices(), 4096, [&](const tbb::blocked_range<int>& range) {
    std::vector<int> out;
    std::vector<Eigen::Vector2d> d;
    std::vector<double> t;
    for (int v = range.begin(); v < range.end(); ++v) {
      if (conn.out_halfedge(v) < 0 || conn.is_boundary_vertex(v)) continue;
      conn.outgoing(v, out);
      const size_t n = out.size();
      d.resize(n);
      t.resize(n);
      for (size_t k = 0; k < n; ++k) d[k] = uv.row(conn.to(out[k])) - uv.row(v);
      for (size_t k = 0; k < n; ++k) {
        const Eigen::Vector2d& a = d[k];
        const Eigen::Vector2d& b = d[(k + 1) % n];
        const double cross = std::abs(a.x() * b.y() - a.y() * b.x()), dot = a.dot(b);
        const double nn = a.norm() * b.norm();
        if (dot >= 0) t[k] = cross / (nn + dot);
        else if (cross > 0) t[k] = (nn - dot) / cross;
        else t[k] = std::tan(std::atan2(cross, dot) / 2);
      }
      for (size_t k = 0; k < n; ++k) w(out[k]) = (t[(k + n - 1) % n] + t[k]) / d[k].norm();
    }
  });
  return w;
}

struct ConvexMapSolver::Impl {
  const Connectivity* conn = nullptr;
  std::vector<int> row_of;         // vertex -> interior row, -1 on the boundary
  std::vector<int> loop_pos;       // vertex -> position in loop, -1 inside
  std::vector<int> rows;           // interior vertices in row order
  std::vector<int> out_at, out_h;  // outgoing half-edges of row r: out_h[out_at[r] .. out_at[r + 1])
  std::vector<int> value_index;    // half-edge -> index into A's values (-1: boundary target)
  std::vector<int> diag_index;     // row -> index of its diagonal entry
  Eigen::SparseMatrix<double> A;
  SparseLuSolver lu;
  Eigen::MatrixXd rhs, x;
  Eigen::VectorXd stashed_values;  // the values of A behind lu's stash
  int n_factorizations = 0;
  double residual = 0;
  explicit Impl(LuBackend b) : lu(b) {}
};

ConvexMapSolver::ConvexMapSolver(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                                 LuBackend backend, const std::vector<int>* vertex_order)
    : impl_(std::make_unique<Impl>(backend)) {
  Impl& m = *impl_;
  m.conn = &conn;
  const int nv = conn.n_vertices();
  require(disk.n_vertices() == nv, "ConvexMapSolver", "mesh and connectivity differ in vertex count");
  m.loop_pos.assign(nv, -1);
  for (size_t i = 0; i < loop.size(); ++i) m.loop_pos[loop[i]] = static_cast<int>(i);
  m.row_of.assign(nv, -1);
  for (int v = 0; v < nv; ++v) {
    if (conn.out_halfedge(v) < 0 || m.loop_pos[v] >= 0) continue;
    if (conn.is_boundary_vertex(v))
      throw InvalidInput("ConvexMapSolver: boundary vertex " + std::to_string(v) + " is not in the loop");
    m.row_of[v] = static_cast<int>(m.rows.size());
    m.rows.push_back(v);
  }
  const int n = static_cast<int>(m.rows.size());
  // Outgoing half-edges per row (CSR), then A's pattern straight in compressed columns: the
  // pattern is symmetric (an interior neighbour's column holds this row), so column c lists c
  // and its interior neighbours, sorted.
  m.out_at.assign(static_cast<size_t>(n) + 1, 0);
  for (int r = 0; r < n; ++r) m.out_at[static_cast<size_t>(r) + 1] = m.out_at[static_cast<size_t>(r)] + conn.valence(m.rows[r]);
  m.out_h.resize(static_cast<size_t>(m.out_at[static_cast<size_t>(n)]));
  {
    std::vector<int> buf;
    for (int r = 0; r < n; ++r) {
      conn.outgoing(m.rows[r], buf);
      std::copy(buf.begin(), buf.end(), m.out_h.begin() + m.out_at[static_cast<size_t>(r)]);
    }
  }
  std::vector<int> outer(static_cast<size_t>(n) + 1, 0), inner;
  inner.reserve(m.out_h.size() + static_cast<size_t>(n));
  for (int c = 0; c < n; ++c) {
    const size_t begin = inner.size();
    inner.push_back(c);
    for (int q = m.out_at[static_cast<size_t>(c)]; q < m.out_at[static_cast<size_t>(c) + 1]; ++q)
      if (const int r = m.row_of[conn.to(m.out_h[static_cast<size_t>(q)])]; r >= 0) inner.push_back(r);
    std::sort(inner.begin() + static_cast<std::ptrdiff_t>(begin), inner.end());
    inner.erase(std::unique(inner.begin() + static_cast<std::ptrdiff_t>(begin), inner.end()), inner.end());
    outer[static_cast<size_t>(c) + 1] = static_cast<int>(inner.size());
  }
  m.A.resize(n, n);
  m.A.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), m.A.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), m.A.innerIndexPtr());
  std::fill(m.A.valuePtr(), m.A.valuePtr() + inner.size(), 0.0);
  // Locate each entry once, so that refills touch values only.
  auto index_of = [&](int r, int c) {
    const int* in = m.A.innerIndexPtr();
    const int begin = m.A.outerIndexPtr()[c], end = m.A.outerIndexPtr()[c + 1];
    return static_cast<int>(std::lower_bound(in + begin, in + end, r) - in);
  };
  m.value_index.assign(conn.n_halfedges(), -1);
  m.diag_index.resize(n);
  for (int r = 0; r < n; ++r) {
    m.diag_index[r] = index_of(r, r);
    for (int q = m.out_at[static_cast<size_t>(r)]; q < m.out_at[static_cast<size_t>(r) + 1]; ++q) {
      const int h = m.out_h[static_cast<size_t>(q)];
      if (m.row_of[conn.to(h)] >= 0) m.value_index[h] = index_of(r, m.row_of[conn.to(h)]);
    }
  }
  std::vector<int> row_order;  // vertex_order as rows, when it lists each row once
  if (vertex_order && n > 0) {
    std::vector<char> seen(static_cast<size_t>(n), 0);
    row_order.reserve(static_cast<size_t>(n));
    for (int v : *vertex_order) {
      const int r = v >= 0 && v < nv ? m.row_of[v] : -1;
      if (r < 0) continue;
      if (seen[static_cast<size_t>(r)]) {
        row_order.clear();
        break;
      }
      seen[static_cast<size_t>(r)] = 1;
      row_order.push_back(r);
    }
    if (static_cast<int>(row_order.size()) != n) row_order.clear();
  }
  if (n > 0) m.lu.analyze(m.A, row_order.empty() ? nullptr : &row_order);
  m.rhs.resize(n, 2);
}

ConvexMapSolver::~ConvexMapSolver() = default;
ConvexMapSolver::ConvexMapSolver(ConvexMapSolver&&) noexcept = default;
ConvexMapSolver& ConvexMapSolver::operator=(ConvexMapSolver&&) noexcept = default;

bool ConvexMapSolver::stash_factorization() {
  Impl& m = *impl_;
  if (m.rows.empty() || !m.lu.stash()) return false;
  m.stashed_values = Eigen::Map<const Eigen::VectorXd>(m.A.valuePtr(), m.A.nonZeros());
  return true;
}

void ConvexMapSolver::release_factorization() { impl_->lu.release(); }

std::vector<int> ConvexMapSolver::vertex_order() const {
  std::vector<int> order = impl_->lu.ordering();
  for (int& r : order) r = impl_->rows[static_cast<size_t>(r)];
  return order;
}

int ConvexMapSolver::n_factorizations() const { return impl_->n_factorizations; }
double ConvexMapSolver::last_residual() const { return impl_->residual; }

Eigen::MatrixX2d ConvexMapSolver::solve(const Eigen::VectorXd& w, const Eigen::MatrixX2d& boundary_uv) {
  Impl& m = *impl_;
  const Connectivity& conn = *m.conn;
  require(w.size() == conn.n_halfedges(), "ConvexMapSolver::solve", "weights must be per half-edge");
  Eigen::MatrixX2d uv = Eigen::MatrixX2d::Zero(conn.n_vertices(), 2);
  for (int v = 0; v < conn.n_vertices(); ++v)
    if (m.loop_pos[v] >= 0) uv.row(v) = boundary_uv.row(m.loop_pos[v]);
  const int n = static_cast<int>(m.rows.size());
  if (n == 0) return uv;
  double* values = m.A.valuePtr();
  m.rhs.setZero();
  for (int r = 0; r < n; ++r) {
    const int* first = m.out_h.data() + m.out_at[static_cast<size_t>(r)];
    const int* last = m.out_h.data() + m.out_at[static_cast<size_t>(r) + 1];
    double sum = 0;
    for (const int* q = first; q != last; ++q) sum += w(*q);
    if (!(sum > 0) || !std::isfinite(sum))
      throw SolverFailure("convex map: non-positive weights at vertex " + std::to_string(m.rows[r]));
    values[m.diag_index[r]] = 1.0;
    for (const int* q = first; q != last; ++q) {
      const int h = *q;
      const double lambda = w(h) / sum;
      if (m.value_index[h] >= 0) {
        values[m.value_index[h]] = -lambda;
      } else {
        m.rhs(r, 0) += lambda * uv(conn.to(h), 0);
        m.rhs(r, 1) += lambda * uv(conn.to(h), 1);
      }
    }
  }
  const bool same_as_stash = m.lu.has_stash() && m.stashed_values.size() == m.A.nonZeros() &&
                             m.stashed_values == Eigen::Map<const Eigen::VectorXd>(m.A.valuePtr(), m.A.nonZeros());
  if (!(same_as_stash && m.lu.unstash(m.A))) {
    m.lu.factorize(m.A);
    ++m.n_factorizations;
  }
  m.x = m.lu.solve(m.rhs);
  const double bmax = std::max(1e-300, m.rhs.cwiseAbs().maxCoeff());
  m.residual = (m.A * m.x - m.rhs).cwiseAbs().maxCoeff() / bmax;
  for (int r = 0; r < n; ++r) uv.row(m.rows[r]) = m.x.row(r);
  return uv;
}

}  // namespace uvbrush
