#include "uvbrush/param/stretch.h"

#include <cmath>
#include <limits>
#include <new>
#include <string>
#include <utility>

#include "uvbrush/assist/reparam.h"
#include "uvbrush/errors.h"
#include "parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

namespace uvbrush {
namespace {

// Per-face 3D area and squared L2 stretch (a + c) / 2 (Sander et al. 2001); returns false on
// a non-positive UV area.
bool face_l2_squared(const TriMesh& m, const Eigen::MatrixX2d& uv, int f, double* A3, double* L2sq, double* A2) {
  const int i = m.F(f, 0), j = m.F(f, 1), k = m.F(f, 2);
  const double s1 = uv(i, 0), t1 = uv(i, 1), s2 = uv(j, 0), t2 = uv(j, 1), s3 = uv(k, 0), t3 = uv(k, 1);
  *A2 = ((s2 - s1) * (t3 - t1) - (s3 - s1) * (t2 - t1)) / 2;
  const Eigen::Vector3d q1 = m.V.row(i), q2 = m.V.row(j), q3 = m.V.row(k);
  *A3 = 0.5 * (q2 - q1).cross(q3 - q1).norm();
  if (!(*A2 > 0)) return false;
  const Eigen::Vector3d Ss = (q1 * (t2 - t3) + q2 * (t3 - t1) + q3 * (t1 - t2)) / (2 * *A2);
  const Eigen::Vector3d St = (q1 * (s3 - s2) + q2 * (s1 - s3) + q3 * (s2 - s1)) / (2 * *A2);
  *L2sq = (Ss.squaredNorm() + St.squaredNorm()) / 2;
  return true;
}

// One map's per-face figures, computed once for both its L2 and its vertex stretch (a round of
// the reweighting needs the map's L2, and the next round the same map's vertex stretch): the
// 3D area A3, A3 L2^2 (+inf on a face with non-positive UV area) and the UV area.
struct FaceFigures {
  Eigen::VectorXd A3, A3_L2sq, A2;
  bool bad = false;  // some face has non-positive UV area
};

void face_figures(const TriMesh& m, const Eigen::MatrixX2d& uv, FaceFigures& out) {
  const int nf = m.n_faces();
  out.A3.resize(nf), out.A3_L2sq.resize(nf), out.A2.resize(nf);
  out.bad = detail::parallel_reduce(0, nf, 8192, false,
      [&](const tbb::blocked_range<int>& r, bool bad) {
        for (int f = r.begin(); f < r.end(); ++f) {
          double A3, L2sq, A2;
          const bool ok = face_l2_squared(m, uv, f, &A3, &L2sq, &A2);
          out.A3(f) = A3, out.A2(f) = A2;
          out.A3_L2sq(f) = ok ? A3 * L2sq : std::numeric_limits<double>::infinity();
          bad = bad || !ok;
        }
        return bad;
      },
      [](bool a, bool b) { return a || b; });
}

// Normalised L2 stretch of a map from its face figures, +inf if any face is invalid. A
// deterministic parallel reduction: the same sums whatever the number of threads.
double map_l2(const FaceFigures& ff) {
  struct Sums {
    double A3 = 0, A2 = 0, L = 0;
  };
  if (ff.bad) return std::numeric_limits<double>::infinity();
  const Sums t = detail::parallel_deterministic_reduce(0, static_cast<int>(ff.A3.size()), 8192, Sums{},
      [&](const tbb::blocked_range<int>& r, Sums acc) {
        for (int f = r.begin(); f < r.end(); ++f) acc.A3 += ff.A3(f), acc.A2 += ff.A2(f), acc.L += ff.A3_L2sq(f);
        return acc;
      },
      [](Sums a, const Sums& b) {
        a.A3 += b.A3, a.A2 += b.A2, a.L += b.L;
        return a;
      });
  return std::sqrt(t.L / t.A3) * std::sqrt(t.A2 / t.A3);
}

double map_l2(const TriMesh& m, const Eigen::MatrixX2d& uv) {
  FaceFigures ff;
  face_figures(m, uv, ff);
  return map_l2(ff);
}

// Per-vertex L2 stretch from a map's face figures: sqrt(sum A3 L2^2 / sum A3) over the faces at
// each vertex, gathered at the corners in face order (the same sums as a serial loop).
Eigen::VectorXd vertex_stretch(const TriMesh& disk, const FaceFigures& ff) {
  Eigen::VectorXd num = Eigen::VectorXd::Zero(disk.n_vertices()), den = num;
  for (int f = 0; f < disk.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      num(disk.F(f, k)) += ff.A3_L2sq(f);
      den(disk.F(f, k)) += ff.A3(f);
    }
  Eigen::VectorXd s(disk.n_vertices());
  for (int v = 0; v < disk.n_vertices(); ++v) s(v) = den(v) > 0 ? std::sqrt(num(v) / den(v)) : 0.0;
  return s;
}

void check_valid(const TriMesh& disk, const Eigen::MatrixX2d& uv, const char* where) {
  const int bad = count_invalid_faces(disk, uv);
  if (bad > 0)
    throw SolverFailure(std::string(where) + ": " + std::to_string(bad) +
                        " flipped or degenerate UV triangle(s) after a convex-combination solve; the boundary "
                        "has chords on a side (interior edges with both ends on one side of the square) or the mesh has degenerate faces",
                        Hint::CircleDomain);
}

}  // namespace

Eigen::VectorXd vertex_stretch(const TriMesh& disk, const Eigen::MatrixX2d& uv) {
  FaceFigures ff;
  face_figures(disk, uv, ff);
  return vertex_stretch(disk, ff);
}

int count_invalid_faces(const TriMesh& disk, const Eigen::MatrixX2d& uv) {
  return detail::parallel_reduce(0, disk.n_faces(), 16384, 0,
      [&](const tbb::blocked_range<int>& r, int bad) {
        for (int f = r.begin(); f < r.end(); ++f) {
          const int i = disk.F(f, 0), j = disk.F(f, 1), k = disk.F(f, 2);
          const double A2 = (uv(j, 0) - uv(i, 0)) * (uv(k, 1) - uv(i, 1)) - (uv(k, 0) - uv(i, 0)) * (uv(j, 1) - uv(i, 1));
          if (!(A2 > 0)) ++bad;
        }
        return bad;
      },
      [](int a, int b) { return a + b; });
}

StretchResult minimize_stretch(const TriMesh& disk, ConvexMapSolver& solver, const Eigen::VectorXd& start_weights,
                               const Eigen::MatrixX2d& boundary_uv, const StretchOptions& o,
                               const Connectivity& conn) {
  require(o.max_iterations >= 0, "minimize_stretch", "max_iterations must be >= 0");
  require(o.eta > 0 && o.eta <= 1, "minimize_stretch", "eta must be in (0, 1], got " + std::to_string(o.eta));
  StretchResult r;
  r.weights = start_weights;
  r.uv = solver.solve(r.weights, boundary_uv);
  r.max_residual = solver.last_residual();
  check_valid(disk, r.uv, "minimize_stretch");
  // Each map's face figures give its L2 and, when a round will start from it, its vertex stretch;
  // they are freed before the next solve. Kept through it (two maps' face arrays, 66 MB at 1.38M
  // faces), they raised the 1.38M-face armadillo's peak by 15 % (2.47 -> 2.84 GB): the heap could
  // not reuse the factorisations' freed blocks around them.
  Eigen::VectorXd sigma;  // the accepted map's vertex stretch
  {
    FaceFigures ff;
    face_figures(disk, r.uv, ff);
    r.l2_stretch = map_l2(ff);
    r.l2_history.push_back(r.l2_stretch);
    if (o.on_round) o.on_round(0, r.l2_stretch, true);
    if (r.l2_stretch > o.screen_above) {
      r.screened_out = true;
      r.factorizations = solver.n_factorizations();
      return r;
    }
    if (o.max_iterations > 0) sigma = vertex_stretch(disk, ff);
  }
  double eta = o.eta;
  double last_gain = 1;  // fraction of L2 the last accepted round gained
  Eigen::VectorXd trial(r.weights.size());
  for (int k = 1; k <= o.max_iterations; ++k) {
    // Divide the spring towards each neighbour j by sigma_j^eta (boundary neighbours too).
    // sigma^eta once per vertex (a pow per half-edge cost six times as many).
    Eigen::VectorXd sigma_eta(sigma.size());
    for (Eigen::Index v = 0; v < sigma.size(); ++v) sigma_eta(v) = std::pow(sigma(v), eta);
    detail::parallel_for(0, conn.n_halfedges(), 16384, [&](const tbb::blocked_range<int>& range) {
      for (int h = range.begin(); h < range.end(); ++h)
        trial(h) = r.weights(h) == 0 ? 0.0 : r.weights(h) / sigma_eta(conn.to(h));
    });
    const Eigen::MatrixX2d uv = solver.solve(trial, boundary_uv);
    r.max_residual = std::max(r.max_residual, solver.last_residual());
    check_valid(disk, uv, "minimize_stretch");
    double l2;
    Eigen::VectorXd trial_sigma;  // only when a next round would start from this map
    {
      FaceFigures ff;
      face_figures(disk, uv, ff);
      l2 = map_l2(ff);
      const bool next = l2 < r.l2_stretch * (1 - 1e-12) && !(l2 > r.l2_stretch * (1 - o.relative_tolerance)) && k < o.max_iterations;
      if (next) trial_sigma = vertex_stretch(disk, ff);
    }
    ++r.rounds;
    const bool accept = l2 < r.l2_stretch * (1 - 1e-12);  // round-off is no drop
    if (o.on_round) o.on_round(k, l2, accept);
    if (accept) {
      // Keep any drop; stop once a round gains less than the tolerance (the tail of the
      // sequence costs one factorisation per round for a few 1e-4 of L2, README).
      const bool converged = l2 > r.l2_stretch * (1 - o.relative_tolerance);
      last_gain = 1 - l2 / r.l2_stretch;
      r.uv = uv;
      sigma = std::move(trial_sigma);
      r.weights = trial;
      r.l2_stretch = l2;
      r.l2_history.push_back(l2);
      ++r.accepted_rounds;
      if (converged) break;
    } else if (o.damping && eta / 2 >= 1.0 / 16 && last_gain >= o.damping_min_gain) {
      eta /= 2;  // a damped step from the accepted weights (measured: lowers L2 further)
    } else {
      break;
    }
  }
  r.factorizations = solver.n_factorizations();
  r.l2_before_polish = r.l2_stretch;
  if (o.polish_steps > 0 && o.max_iterations > 0) {
    if (disk.n_vertices() <= o.polish_max_vertices) {
      // The polish: Newton steps on L2^2 from the reweighted map (StretchOptions::polish_steps).
      // Regions do not exist here: every face weighs 1 and only the border is frozen. The
      // reweighting's factorisation is not needed any more: released before the Newton system's
      // (the multifrontal and UMFPACK factors are freed; KLU's, small, stay with the solver).
      DescentOptions d;
      d.elimination_order = solver.vertex_order();  // the same graph: no second AMD
      solver.release_factorization();
      d.global_steps = o.polish_steps;
      d.max_sweeps = 0;
      d.fallback_sweeps = 0;
      d.relative_tolerance = 0;
      const int rounds = r.rounds;
      if (o.on_round) d.on_sweep = [&o, rounds](int k, double) { o.on_round(rounds + k, 0.0, true); };  // a job's cancel
      try {
        const DescentResult p = descent_reparameterize(disk, conn, r.uv, Eigen::VectorXd::Ones(disk.n_faces()),
                                                       std::vector<Region>(static_cast<size_t>(disk.n_faces()), Region::None), d);
        const double l2 = map_l2(disk, p.uv);
        if (p.global_steps > 0 && l2 < r.l2_stretch && count_invalid_faces(disk, p.uv) == 0) {
          r.uv = p.uv;
          r.l2_stretch = l2;
          r.l2_history.push_back(l2);
          r.polish_steps = p.global_steps;
        }
      } catch (const SolverFailure&) {  // the Newton system could not be factorised: the reweighted map stands
      } catch (const std::bad_alloc&) {
      }
    }
    // The spring constants handed on are the final map's reproducing weights, polished or not, so
    // that a map read back (assist --init, the same function) gives the same spring as this one.
    r.weights = reproducing_weights(disk, conn, r.uv);
  }
  return r;
}

StretchResult minimize_stretch(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                               const Eigen::MatrixX2d& boundary_uv, const StretchOptions& options) {
  require(static_cast<int>(boundary_uv.rows()) == static_cast<int>(loop.size()), "minimize_stretch",
          "boundary_uv must have one row per loop vertex");
  ConvexMapSolver solver(disk, conn, loop, options.backend);
  return minimize_stretch(disk, solver, convex_weights(disk, conn, options.start), boundary_uv, options, conn);
}

}  // namespace uvbrush
