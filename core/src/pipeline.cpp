#include "uvbrush/pipeline.h"

#include <array>
#include <algorithm>
#include <chrono>
#include <optional>
#include <tuple>
#include <mutex>
#include <numeric>
#include <limits>
#include <memory>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/geometry.h"
#include "uvbrush/cut/cut_to_disk.h"
#include "uvbrush/param/boundary.h"
#include "uvbrush/param/gi_boundary.h"

#include "cut/cut_internal.h"

namespace uvbrush {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Domain parse_domain(const std::string& s) {
  if (s == "square") return Domain::Square;
  if (s == "circle") return Domain::Circle;
  throw InvalidInput("domain: unknown '" + s + "' (expected square or circle)");
}

Method parse_method(const std::string& s) {
  if (s == "yoshizawa") return Method::Yoshizawa;
  if (s == "floater") return Method::Floater;
  if (s == "meanvalue") return Method::MeanValue;
  if (s == "tutte") return Method::Tutte;
  throw InvalidInput("method: unknown '" + s + "' (expected yoshizawa, floater, meanvalue or tutte)");
}

const char* to_string(Domain d) { return d == Domain::Square ? "square" : "circle"; }
const char* to_string(Method m) {
  switch (m) {
    case Method::Yoshizawa: return "yoshizawa";
    case Method::Floater: return "floater";
    case Method::MeanValue: return "meanvalue";
    case Method::Tutte: return "tutte";
  }
  return "?";
}

namespace {

// Whether `p` was built for exactly r's disk: the cut's (no vertex inserted since), the same
// wedges and the same boundary loop.
bool prepared_for(const PreparedConvexMap* p, const ParamResult& r) {
  return p && p->conn && r.inserted_vertices == 0 && p->conn->n_vertices() == r.disk.mesh.n_vertices() &&
         p->conn->n_faces() == r.disk.mesh.n_faces() && p->conn->n_boundary_loops() == 1 &&
         p->conn->boundary_loops()[0] == r.disk.loop;
}

// The cut's elimination order (CutResult::disk_order) as r's disk's wedges, when r's disk is the
// cut's; empty otherwise.
std::vector<int> cut_disk_order(const ParamResult& r) {
  if (r.inserted_vertices != 0 || r.cut.disk_order.empty()) return {};
  return interior_wedge_order(r.disk, r.cut.disk_order);  // ConvexMapSolver ignores it unless it lists every row once
}

// Boundary + interior on a given disk; fills everything but the cut figures.
void map_disk(const TriMesh& mesh, const ParamOptions& o, ParamResult& r, const BoundaryUv* fixed = nullptr,
              PreparedConvexMap* prepared = nullptr) {
  require(o.corner_candidates >= 1, "parameterize", "corner_candidates must be >= 1");
  auto t0 = std::chrono::steady_clock::now();
  // The cut's connectivity of this very disk when it handed one over (no vertex inserted since).
  std::optional<Connectivity> own_conn;
  const bool cut_conn = prepared_for(prepared, r);
  const Connectivity& dconn = cut_conn ? *prepared->conn : own_conn.emplace(r.disk.mesh.F, r.disk.mesh.n_vertices());

  t0 = std::chrono::steady_clock::now();
  StretchOptions so = o.stretch;
  switch (o.method) {
    case Method::Yoshizawa: break;
    case Method::Floater: so.start = WeightKind::Floater, so.max_iterations = 0; break;
    case Method::MeanValue: so.start = WeightKind::MeanValue, so.max_iterations = 0; break;
    case Method::Tutte: so.start = WeightKind::Tutte, so.max_iterations = 0; break;
  }
  // The cut's analysed system of this very disk (no vertex inserted since), when free: its
  // stashed mean-value factorisation serves the first solve (README "Performance").
  std::unique_lock<std::mutex> reuse;
  std::optional<ConvexMapSolver> own;
  ConvexMapSolver* solver_ptr = nullptr;
  if (cut_conn && prepared->solver && so.backend == LuBackend::Auto) {
    reuse = std::unique_lock<std::mutex>(prepared->busy, std::try_to_lock);
    if (reuse.owns_lock()) solver_ptr = prepared->solver.get();
  }
  if (!solver_ptr) {
    // The cut's order, as the cut's own system had it: the same map whichever solver serves.
    const std::vector<int> order = cut_disk_order(r);
    solver_ptr = &own.emplace(r.disk.mesh, dconn, r.disk.loop, so.backend, order.empty() ? nullptr : &order);
  }
  ConvexMapSolver& solver = *solver_ptr;
  const Eigen::VectorXd w0 = convex_weights(r.disk.mesh, dconn, so.start);
  r.time_ms["setup"] = ms_since(t0);

  t0 = std::chrono::steady_clock::now();
  const int candidates = o.domain == Domain::Square && !fixed ? o.corner_candidates : 1;
  StretchResult best;
  best.l2_stretch = std::numeric_limits<double>::infinity();
  std::array<int, 4> previous_corners{-2, -2, -2, -2};
  for (int c = 0; c < candidates; ++c) {
    const BoundaryUv b = fixed ? *fixed
                         : o.domain == Domain::Circle ? circle_boundary(r.disk.mesh, r.disk.loop)
                                                      : square_boundary(r.disk.mesh, dconn, r.disk.loop, c, [&o](double f) {
                                                          if (o.on_progress) o.on_progress("boundary", f);
                                                        });
    if (c > 0 && b.corners == previous_corners) break;  // fewer distinct placements than asked for
    previous_corners = b.corners;
    StretchResult s = minimize_stretch(r.disk.mesh, solver, w0, b.uv, so, dconn);
    if (s.l2_stretch < best.l2_stretch) {
      best = std::move(s);
      r.chords_on_a_side = b.chords_on_a_side;
    }
    if (o.on_progress) o.on_progress("parameterize", double(c + 1) / candidates);
  }
  r.time_ms["solve"] = ms_since(t0);
  solver.release_factorization();
  if (reuse.owns_lock()) reuse.unlock();

  r.disk_uv = best.uv;
  r.weights = best.weights;
  r.l2_history = best.l2_history;
  r.iterations = best.rounds;
  r.polish_steps = best.polish_steps;
  r.l2_before_polish = best.l2_before_polish;
  r.uv.uv = best.uv;
  r.uv.F_uv = r.disk.mesh.F;
  t0 = std::chrono::steady_clock::now();
  r.metrics = uv_metrics(mesh, r.uv);
  r.time_ms["metrics"] = ms_since(t0);
}

ParamResult map_existing_disk(const TriMesh& mesh, const Connectivity& conn, const ParamOptions& o,
                              std::chrono::steady_clock::time_point t0) {
  ParamResult r;
  r.mesh = mesh;
  r.face_parent.resize(mesh.n_faces());
  std::iota(r.face_parent.begin(), r.face_parent.end(), 0);
  r.disk = disk_from_mesh(mesh, conn);
  r.time_ms["connectivity"] = ms_since(t0);
  // Square: chords that every corner placement leaves on a side (a fan-triangulated polygon, an
  // ear triangle) are split at their midpoints (R4), as on a sliced closed mesh. One round
  // suffices: the loop keeps its vertices, and a split edge's halves end at the new vertex.
  if (o.domain == Domain::Square && r.disk.mesh.n_faces() > 0 && r.disk.loop.size() >= 4) {
    const auto t1 = std::chrono::steady_clock::now();
    const BoundaryUv b = square_boundary(r.disk.mesh, Connectivity(r.disk.mesh.F, r.disk.mesh.n_vertices()), r.disk.loop, 0,
                                         [&o](double f) {
                                           if (o.on_progress) o.on_progress("boundary", f);
                                         });
    if (!b.bad_chords.empty()) {
      if (!o.allow_insertion)
        throw InvalidInput("parameterize: " + std::to_string(b.bad_chords.size()) +
                               " chord(s) (interior edges with both ends on one side of the square) remain and vertex insertion is off",
                           Hint::AllowInsertion);
      for (auto [a, c] : b.bad_chords) {
        detail::split_edge(r.mesh, r.face_parent, r.disk.wedge_vertex[a], r.disk.wedge_vertex[c]);
        ++r.inserted_vertices;
      }
      r.disk = disk_from_mesh(r.mesh, Connectivity(r.mesh.F, r.mesh.n_vertices()));
    }
    r.time_ms["boundary"] = ms_since(t1);
  }
  map_disk(r.mesh, o, r);
  return r;
}

}  // namespace

// Splits edge (a, b) at its midpoint: the new vertex is appended; each face on the edge keeps
// its index for the half at `a` and appends the half at `b` (orientation kept).
void detail::split_edge(TriMesh& m, std::vector<int>& face_parent, int a, int b) {
  const int v = m.n_vertices();
  m.V.conservativeResize(v + 1, 3);
  m.V.row(v) = 0.5 * (m.V.row(a) + m.V.row(b));
  const int nf = m.n_faces();
  std::vector<Eigen::Vector3i> added;
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int x = m.F(f, k), y = m.F(f, (k + 1) % 3), z = m.F(f, (k + 2) % 3);
      if (!((x == a && y == b) || (x == b && y == a))) continue;
      m.F.row(f) << x, v, z;
      added.emplace_back(v, y, z);
      face_parent.push_back(face_parent[f]);
      break;
    }
  m.F.conservativeResize(nf + static_cast<int>(added.size()), 3);
  for (size_t i = 0; i < added.size(); ++i) m.F.row(nf + static_cast<int>(i)) = added[i];
}

ParamResult parameterize_disk(const TriMesh& mesh, const ParamOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  ParamResult r = map_existing_disk(mesh, Connectivity(mesh.F, mesh.n_vertices()), o, t0);
  r.options = without_callbacks(o);
  return r;
}

bool detail::needs_cut(const Connectivity& conn, const ParamOptions& o) {
  return !conn.is_disk() || o.cut.augment > 0 || !o.cut.seams.empty();
}

CutOptions detail::effective_cut_options(const ParamOptions& o) {
  CutOptions c = o.cut;
  c.stretch = o.stretch;
  c.stretch.on_round = {};
  if (!c.on_progress) c.on_progress = o.on_progress;  // a job's cancellation reaches the cut
  return c;
}

ParamResult parameterize(const TriMesh& mesh, const ParamOptions& o, const CutResult* precomputed) {
  ParamResult r = detail::parameterize(mesh, o, precomputed, nullptr);
  r.options = without_callbacks(o);
  return r;
}

ParamOptions without_callbacks(ParamOptions o) {
  o.on_progress = {};
  o.stretch.on_round = {};
  o.cut.on_augment = {};
  o.cut.on_progress = {};
  o.cut.stretch.on_round = {};
  return o;
}

AssistOptions without_callbacks(AssistOptions o) {
  o.descent.on_sweep = {};
  return o;
}

namespace {
constexpr int kFoldRetryPhases = 8;  ///< corner phases tried when a square map folds
/// Meshes up to this many faces are also mapped with the untightened cut (detail::parameterize):
/// 0.1-1 s on the shared meshes with handles; a 284k-face genus-8 slab would pay ~5 s more.
constexpr int kUntightenedCheckFaces = 200000;
ParamResult parameterize_once(const TriMesh& mesh, const ParamOptions& o, const CutResult* precomputed,
                              PreparedConvexMap* prepared);
}  // namespace

ParamResult detail::parameterize(const TriMesh& mesh, const ParamOptions& o, const CutResult* precomputed,
                                 PreparedConvexMap* prepared, bool own_cut) {
  try {
    ParamResult r = parameterize_once(mesh, o, precomputed, prepared);
    // Auto's other candidate cut (CutResult::alternatives) is mapped on the square too; the lower
    // L2 stretch is kept.
    std::vector<CutResult> alternatives = std::move(r.cut.alternatives);
    r.cut.alternatives.clear();
    if (o.domain == Domain::Square)
      for (const CutResult& alt : alternatives) {
        try {
          ParamResult r2 = parameterize_once(mesh, o, &alt, nullptr);
          if (r2.metrics.l2_stretch < r.metrics.l2_stretch) {
            r2.time_ms["cut"] = r.time_ms["cut"];
            r = std::move(r2);
          }
        } catch (const InvalidInput&) {  // the kept map stands
        } catch (const SolverFailure&) {
        }
      }
    // The tightened cut is shorter, but the square map's stretch follows the cut's layout, not its
    // length alone (fertility: 1.43 % tightened, L2 1.89; 2.12 % as peeled, L2 1.80). Up to
    // kUntightenedCheckFaces faces the untightened cut is mapped too and the lower L2 kept.
    if ((own_cut || !precomputed) && o.domain == Domain::Square && o.cut.tighten_steps > 0 && r.cut.tightened_paths > 0 &&
        mesh.n_faces() <= kUntightenedCheckFaces) {
      ParamOptions o2 = o;
      o2.cut.tighten_steps = 0;
      try {
        ParamResult r2 = detail::parameterize(mesh, o2, nullptr, nullptr);
        if (r2.metrics.l2_stretch < r.metrics.l2_stretch) r = std::move(r2);
      } catch (const InvalidInput&) {
      } catch (const SolverFailure&) {
      }
    }
    return r;
  } catch (const SolverFailure&) {
    // InitialCut::Auto picks the peeling's cut or the shortest loops by their circle maps; when the
    // square map of that cut folds (a pocket with both sides on one side of the square collapses
    // in double precision), the other one is tried before giving up.
    if (o.cut.initial != InitialCut::Auto || o.domain != Domain::Square) throw;
    const Connectivity conn(mesh.F, mesh.n_vertices());
    if (conn.n_boundary_loops() != 0 || conn.genus() == 0) throw;
    for (InitialCut other : {InitialCut::Peel, InitialCut::Loops}) {
      if (precomputed && precomputed->initial == other) continue;
      ParamOptions o2 = o;
      o2.cut.initial = other;
      try {
        return parameterize_once(mesh, o2, nullptr, nullptr);
      } catch (const SolverFailure&) {
      }
    }
    throw;
  }
}

namespace {
ParamResult parameterize_once(const TriMesh& mesh, const ParamOptions& o, const CutResult* precomputed,
                              PreparedConvexMap* prepared) {
  const auto t0 = std::chrono::steady_clock::now();
  const Connectivity conn(mesh.F, mesh.n_vertices());
  if (!detail::needs_cut(conn, o)) return map_existing_disk(mesh, conn, o, t0);
  ParamResult r;
  std::shared_ptr<PreparedConvexMap> own_prepared;
  if (!precomputed) {
    r.cut = detail::cut_to_disk(mesh, conn, detail::effective_cut_options(o), &own_prepared);
    prepared = own_prepared.get();
  } else {
    r.cut = *precomputed;
  }
  r.was_cut = true;
  r.disk = r.cut.disk;
  r.mesh = mesh;
  r.face_parent.resize(mesh.n_faces());
  std::iota(r.face_parent.begin(), r.face_parent.end(), 0);
  r.time_ms["cut"] = ms_since(t0);
  if (o.domain == Domain::Circle) {
    map_disk(mesh, o, r, nullptr, prepared);
    return r;
  }
  // Square: geometry-image boundary; chords it cannot avoid are split at their midpoints (R4)
  // and the same cut is sliced again. Splitting never touches a cut edge.
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<std::pair<int, int>> cut_pairs;
  for (int e = 0; e < conn.n_edges(); ++e)
    if (r.cut.is_cut[e]) cut_pairs.emplace_back(conn.from(conn.edge_halfedge(e)), conn.to(conn.edge_halfedge(e)));
  std::vector<char> is_cut = r.cut.is_cut;
  for (int round = 0;; ++round) {
    // Round 0 maps the input mesh and the cut's own disk: their connectivities exist already.
    std::optional<Connectivity> own_wconn, own_dconn;
    const Connectivity& wconn = round == 0 ? conn : own_wconn.emplace(r.mesh.F, r.mesh.n_vertices());
    if (round > 0) {
      is_cut.assign(wconn.n_edges(), 0);
      for (auto [a, b] : cut_pairs)
        for (int h : wconn.outgoing(a))
          if (wconn.to(h) == b) is_cut[wconn.edge(h)] = 1;
      for (auto [a, b] : cut_pairs)
        for (int h : wconn.outgoing(b))
          if (wconn.to(h) == a) is_cut[wconn.edge(h)] = 1;
      r.disk = slice_along(r.mesh, wconn, is_cut);
    }
    const bool cut_conn = round == 0 && prepared_for(prepared, r);
    const Connectivity& dconn = cut_conn ? *prepared->conn : own_dconn.emplace(r.disk.mesh.F, r.disk.mesh.n_vertices());
    GiBoundary gi = geometry_image_boundary(r.mesh, wconn, is_cut, r.disk, dconn, o.grid - 1);
    if (gi.feasible) {
      // A long pocket of the disk with both sides on one side of the square can fold in double
      // precision; other corner phases (spread over the perimeter) put a corner inside it.
      for (int rank = 0;; ++rank) {
        r.grid_intervals = gi.grid_intervals;
        r.cut.cut_paths = gi.paths;
        r.time_ms["boundary"] = ms_since(t1);
        try {
          map_disk(r.mesh, o, r, &gi.boundary, rank == 0 ? prepared : nullptr);
          return r;
        } catch (const SolverFailure&) {
          if (rank + 1 >= kFoldRetryPhases) throw;
        }
        GiBoundary next = geometry_image_boundary(r.mesh, wconn, is_cut, r.disk, dconn, o.grid - 1, rank + 1);
        if (!next.feasible) throw SolverFailure("parameterize: every corner placement tried folds the square map", Hint::CircleDomain);
        gi = std::move(next);
      }
    }
    if (!o.allow_insertion || round >= 4)
      throw InvalidInput("parameterize: " + std::to_string(gi.bad_chords.size()) +
                             " chord(s) (interior edges with both ends on one side of the square) remain" +
                             (o.allow_insertion ? " after 4 rounds of vertex insertion" : " and vertex insertion is off"),
                         o.allow_insertion ? Hint::CircleDomain : Hint::AllowInsertion);
    for (auto [a, b] : gi.bad_chords) {
      detail::split_edge(r.mesh, r.face_parent, a, b);
      ++r.inserted_vertices;
    }
  }
}

}  // namespace

ParamResult detail::chart_of_uv(const TriMesh& mesh, const UvMap& uv) {
  require(uv.F_uv.rows() == mesh.F.rows(), "chart_from_uv", "UV faces and mesh faces differ in number");
  ParamResult r;
  r.mesh = mesh;
  r.face_parent.resize(mesh.n_faces());
  std::iota(r.face_parent.begin(), r.face_parent.end(), 0);
  const int nw = static_cast<int>(uv.uv.rows());
  const Connectivity chart(uv.F_uv, nw);
  require(chart.is_disk(), "map",
          "the UV chart is not one disk (" + std::to_string(chart.n_components()) + " chart(s), " +
              std::to_string(chart.n_boundary_loops()) + " boundary loop(s)); expected one square chart from uvbrush");
  r.disk.wedge_vertex.assign(nw, -1);
  for (int f = 0; f < mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) r.disk.wedge_vertex[uv.F_uv(f, k)] = mesh.F(f, k);
  r.disk.mesh.V = Eigen::MatrixX3d::Zero(nw, 3);
  for (int w = 0; w < nw; ++w)
    if (r.disk.wedge_vertex[w] >= 0) r.disk.mesh.V.row(w) = mesh.V.row(r.disk.wedge_vertex[w]);
  r.disk.mesh.F = uv.F_uv;
  r.disk.loop = chart.boundary_loops()[0];
  for (int w : r.disk.loop) {
    const double s = uv.uv(w, 0), t = uv.uv(w, 1);
    require(std::min({s, 1 - s, t, 1 - t}) <= 1e-9 && s >= -1e-12 && t >= -1e-12 && s <= 1 + 1e-12 && t <= 1 + 1e-12,
            "map", "boundary UV " + std::to_string(w) +
                       " is not on the unit square's perimeter (a square map is needed: a circle map has no geometry image)");
  }
  r.disk_uv = uv.uv;
  require(count_invalid_faces(r.disk.mesh, r.disk_uv) == 0, "map", "the UV map has flipped or degenerate triangles");
  r.uv = uv;
  r.was_cut = true;
  r.metrics = uv_metrics(mesh, uv);
  return r;
}

std::string detail::recover_spring_weights(ParamResult& r) {
  // The spring constants of a map read back: the weights that reproduce it (mean value
  // coordinates in its UV rings), O(#faces) and exact for any flip-free map, as the ones
  // parameterize() hands over after its polish (no Yoshizawa run again).
  const Connectivity dconn(r.disk.mesh.F, static_cast<int>(r.disk_uv.rows()));
  if (count_invalid_faces(r.disk.mesh, r.disk_uv) > 0) {
    r.weights = convex_weights(r.disk.mesh, dconn, WeightKind::MeanValue);
    return "the init map has flipped or degenerate triangles; the spring solver starts from mean value weights";
  }
  r.weights = reproducing_weights(r.disk.mesh, dconn, r.disk_uv);
  return {};
}

ParamResult chart_from_uv(const TriMesh& mesh, const UvMap& uv, std::string* warning) {
  ParamResult r = detail::chart_of_uv(mesh, uv);
  const std::string w = detail::recover_spring_weights(r);
  if (warning) *warning = w;
  return r;
}

std::vector<int> fixed_wedges(const TriMesh& disk, const std::vector<Region>& labels) {
  std::vector<char> on(static_cast<size_t>(disk.n_vertices()), 0);
  for (int f = 0; f < disk.n_faces(); ++f)
    if (labels[static_cast<size_t>(f)] == Region::Fixed)
      for (int k = 0; k < 3; ++k) on[static_cast<size_t>(disk.F(f, k))] = 1;
  std::vector<int> out;
  for (int w = 0; w < disk.n_vertices(); ++w)
    if (on[static_cast<size_t>(w)]) out.push_back(w);
  return out;
}

AssistSolver parse_assist_solver(const std::string& s) {
  if (s == "descent") return AssistSolver::Descent;
  if (s == "spring") return AssistSolver::Spring;
  throw InvalidInput("solver: unknown '" + s + "' (expected descent or spring)");
}

namespace {

// R_a's density over the rest's, from R_a's density and its 3D-area share.
double density_ratio(double density_a, double area_share_a) {
  const double rest = (1 - density_a * area_share_a) / (1 - area_share_a);
  return rest > 0 ? density_a / rest : std::numeric_limits<double>::infinity();
}

// The (log) strengths around `best` (the solve closest to the goal) when every solve is below the
// goal and the nearest ones on both sides of best gave lower ratios: the ratio peaks inside.
std::optional<std::pair<double, double>> peak_interval(const std::vector<std::pair<double, double>>& tried, double best,
                                                       double goal) {
  double best_r = -std::numeric_limits<double>::infinity();
  std::optional<double> left, right;
  for (const auto& [ls, lr] : tried) {
    if (lr >= goal) return std::nullopt;
    if (ls == best) best_r = lr;
  }
  for (const auto& [ls, lr] : tried) {
    if (ls < best && (!left || ls > *left) && lr < best_r) left = ls;
    if (ls > best && (!right || ls < *right) && lr < best_r) right = ls;
  }
  // Only a neighbour that is itself lower counts: the nearest solve on each side.
  for (const auto& [ls, lr] : tried) {
    if (left && ls < best && ls > *left) return std::nullopt;
    if (right && ls > best && ls < *right) return std::nullopt;
  }
  if (!left || !right) return std::nullopt;
  return std::make_pair(*left, *right);
}

// The 1-D search of one target ratio on (log strength, log ratio): secant steps until the goal is
// bracketed, then regula falsi inside the bracket (kept off its ends); when every solve is below
// the goal and the ratio fell on both sides of the best one (the descent's step budget ends
// further from the optimum at high strengths, so the ratio has a peak), it probes the wider side
// of the peak until the peak is narrow.
class RatioSearch {
 public:
  RatioSearch(double goal, double log_s, double log_r) : goal_(goal), s_now_(log_s), r_now_(log_r) {
    best_err_ = std::abs(log_r - goal), best_s_ = log_s;
    bracket(log_s, log_r);
    tried_.emplace_back(log_s, log_r);
  }
  /// The next log strength to solve at; nullopt: nothing left to try. Never at or above the
  /// strength of a degenerate solve: a proposal there bisects between the best solve and it.
  std::optional<double> propose() const {
    const double ref = std::min(best_s_, s_now_);
    if (capped() && !(ref < cap_)) {  // the start was degenerate: strength 1, then down by e^3 a step
      if (cap_ > 0) return 0.0;
      return cap_ - 3 > kMinLogStrength ? std::optional<double>(cap_ - 3) : std::nullopt;
    }
    const std::optional<double> p = propose_free();
    if (!p || *p < cap_) return p;
    if (cap_ - ref < 0.02) return std::nullopt;
    return (ref + cap_) / 2;
  }
  /// A solve at `log_s` gave a degenerate map: no strength from there up is tried. The first solve
  /// (the constructor's) too: then any sane solve is better.
  void record_degenerate(double log_s) {
    cap_ = std::min(cap_, log_s);
    if (tried_.size() == 1 && tried_.front().first == log_s) best_err_ = std::numeric_limits<double>::infinity();
  }
  bool capped() const { return cap_ < std::numeric_limits<double>::infinity(); }

 private:
  std::optional<double> propose_free() const {
    if (has_lo_ && has_hi_) {
      const double t = std::clamp((goal_ - lo_.second) / (hi_.second - lo_.second), 0.1, 0.9);
      return lo_.first + t * (hi_.first - lo_.first);
    }
    if (const auto peak = peak_interval(tried_, best_s_, goal_)) {
      if (peak->second - peak->first < 0.02) return std::nullopt;  // its top is the largest ratio
      return best_s_ - peak->first > peak->second - best_s_ ? (peak->first + best_s_) / 2 : (best_s_ + peak->second) / 2;
    }
    const double dir = goal_ > r_now_ ? 1.0 : -1.0;
    double step = dir;
    if (has_prev_ && s_now_ != prev_.first) {
      const double slope = (r_now_ - prev_.second) / (s_now_ - prev_.first);
      if (slope > 1e-3) step = std::clamp((goal_ - r_now_) / slope, -3.0, 3.0);
      if (step * dir < 0.5) step = 0.5 * dir;
    }
    const double next = std::clamp(s_now_ + step, kMinLogStrength, kMaxLogStrength);
    if (next == s_now_) return std::nullopt;  // at the end of the strength range
    return next;
  }

 public:
  /// A solve at log strength `log_s` gave log ratio `log_r`; true when it is this search's best.
  bool record(double log_s, double log_r) {
    prev_ = {s_now_, r_now_}, has_prev_ = true;
    s_now_ = log_s, r_now_ = log_r;
    bracket(log_s, log_r);
    tried_.emplace_back(log_s, log_r);
    if (!(std::abs(log_r - goal_) < best_err_)) return false;
    best_err_ = std::abs(log_r - goal_), best_s_ = log_s;
    return true;
  }
  double best_error() const { return best_err_; }
  double best_log_strength() const { return best_s_; }

 private:
  static constexpr double kMinLogStrength = -13.815510557964274, kMaxLogStrength = 13.815510557964274;  // 1e-6, 1e6
  void bracket(double ls, double lr) {
    if (lr < goal_ && (!has_lo_ || ls > lo_.first)) lo_ = {ls, lr}, has_lo_ = true;
    if (lr >= goal_ && (!has_hi_ || ls < hi_.first)) hi_ = {ls, lr}, has_hi_ = true;
  }
  double goal_, s_now_, r_now_, best_err_, best_s_;
  double cap_ = std::numeric_limits<double>::infinity();
  std::pair<double, double> lo_{0, 0}, hi_{0, 0};  // plain pairs and flags: GCC 12 flags optionals here
  bool has_lo_ = false, has_hi_ = false;
  std::pair<double, double> prev_{0, 0};  // the solve before the last (a plain pair: GCC 12 flags an optional here)
  bool has_prev_ = false;
  std::vector<std::pair<double, double>> tried_;
};

}  // namespace

AssistResult assist(const ParamResult& initial, const std::vector<Region>& labels, int n_input_vertices,
                    const AssistOptions& o, const std::vector<RatioGroup>& groups) {
  const auto t0 = std::chrono::steady_clock::now();
  const TriMesh& mesh = initial.mesh;
  require(static_cast<int>(labels.size()) == mesh.n_faces(), "assist", "need one region label per face");
  const Connectivity conn(mesh.F, mesh.n_vertices());
  const TriMesh& disk = initial.disk.mesh;
  const Connectivity dconn(disk.F, disk.n_vertices());
  AssistResult r;
  const std::vector<int> fixed = fixed_wedges(disk, labels);
  std::unique_ptr<SpringReparameterizer> spring;  // built once, re-solved per strength
  bool spring_failed = false;
  // The rounds of the first spring solve, which every later solve of a ratio search takes too:
  // stopped by its tolerance, the round count jumps with the strength and so does the ratio
  // (armadillo head ball: 1.79 at strength 0.55, 2.34 at 0.6, so 2 +- 5 % did not exist).
  int spring_rounds = 0;
  // A search never returns a degenerate map: a solve whose L2 stretch is over 4x the initial
  // map's is no candidate, and no larger strength is tried (the spring's ratio on the knight's
  // labels still crept up at strength 1e6, with L2 1.4e6; the targets met on fandisk and
  // armadillo stay within 1.8x).
  const double degenerate_l2 = 4 * initial.metrics.l2_stretch;
  auto degenerate = [&](const Eigen::MatrixX2d& m) {
    UvMap u = initial.uv;
    u.uv = m;
    return !(l2_stretch(mesh, u) <= degenerate_l2);
  };
  // One solve with face weights `w`, from `start`; sets r.iterations and the warnings of that solve.
  auto solve = [&](const Eigen::VectorXd& w, const Eigen::MatrixX2d& start, std::vector<std::string>& warnings) {
    if (o.solver == AssistSolver::Spring && !spring_failed) {
      // R_f's wedges are constrained like the boundary (ALGORITHMS.md 17.6), so they stay
      // bit-identical; should the constraint fold a triangle, the descent (which keeps R_f by never
      // moving it) serves instead, and the result says so.
      try {
        if (!spring)
          spring = std::make_unique<SpringReparameterizer>(disk, dconn, initial.disk.loop, initial.weights, initial.disk_uv,
                                                           o.spring, fixed);
        Eigen::MatrixX2d uv = spring->run(w, spring_rounds);
        r.iterations = spring->last_iterations();
        if (spring_rounds == 0) spring_rounds = r.iterations;
        if (spring->last_shortened_steps() > 0)
          warnings.push_back("R_f's constraints shortened " + std::to_string(spring->last_shortened_steps()) +
                             " spring step(s) to keep every triangle (less density than without R_f)");
        return uv;
      } catch (const SolverFailure& e) {
        if (fixed.empty()) throw;
        spring_failed = true;
        warnings.push_back(std::string(e.what()) + "; the descent solver was used instead");
      }
    }
    const DescentResult d = descent_reparameterize(disk, dconn, start, w, labels, o.descent);
    r.iterations = d.global_steps + d.sweeps;
    r.global_steps = d.global_steps;
    if (d.newton_stopped)
      warnings.push_back("the descent's Newton steps stopped after " + std::to_string(d.global_steps) + " of " +
                         std::to_string(o.descent.global_steps) + " (no further descent step); " + std::to_string(d.sweeps) +
                         " vertex sweeps continued");
    return d.uv;
  };

  // Parts of R_a, each with its strength: the named groups, then "adjust" (R_a in no group).
  const int nf = mesh.n_faces();
  std::vector<int> part(static_cast<size_t>(nf), -1);
  std::vector<std::string> names;
  std::vector<double> goals;  // target ratio per part, 0: none
  for (const RatioGroup& g : groups) {
    for (int f : g.faces) {
      require(f >= 0 && f < nf, "assist", "group '" + g.name + "': face id " + std::to_string(f) + " out of range");
      if (labels[static_cast<size_t>(f)] != Region::Adjust) continue;  // fixed wins; non-R_a faces are no part
      if (part[static_cast<size_t>(f)] >= 0 && part[static_cast<size_t>(f)] != static_cast<int>(names.size()))
        throw InvalidInput("selection: face " + std::to_string(f) + " is in groups '" + names[part[static_cast<size_t>(f)]] +
                           "' and '" + g.name + "'");
      part[static_cast<size_t>(f)] = static_cast<int>(names.size());
    }
    names.push_back(g.name);
    goals.push_back(g.ratio);
  }
  const int ungrouped = static_cast<int>(names.size());
  names.emplace_back("adjust");
  goals.push_back(o.adjust_ratio);
  for (int f = 0; f < nf; ++f)
    if (labels[static_cast<size_t>(f)] == Region::Adjust && part[static_cast<size_t>(f)] < 0) part[static_cast<size_t>(f)] = ungrouped;
  const int np = static_cast<int>(names.size());

  // 3D area per part and of the rest (faces outside R_a); a part's density ratio is its UV-area
  // share over its 3D-area share, divided by the rest's.
  const Eigen::VectorXd A = face_areas(mesh);
  std::vector<double> area(static_cast<size_t>(np), 0.0), faces_of(static_cast<size_t>(np), 0.0);
  double area_rest = 0, area_total = 0;
  for (int f = 0; f < nf; ++f) {
    area_total += A(f);
    if (part[static_cast<size_t>(f)] >= 0) area[static_cast<size_t>(part[static_cast<size_t>(f)])] += A(f), ++faces_of[static_cast<size_t>(part[static_cast<size_t>(f)])];
    else area_rest += A(f);
  }
  const double area_share = area_total > 0 ? (area_total - area_rest) / area_total : 0;  // R_a's share of the 3D area
  for (int p = 0; p < ungrouped; ++p)
    if (faces_of[static_cast<size_t>(p)] == 0)
      throw InvalidInput("selection: group '" + names[static_cast<size_t>(p)] +
                         "' has no R_a faces (it is empty, misses the mesh, or all its faces are fixed)");
  std::vector<std::string> early;  // warnings about the request itself
  const bool any_fixed = std::any_of(labels.begin(), labels.end(), [](Region l) { return l == Region::Fixed; });
  if (area_share == 0 && !any_fixed)
    early.push_back(o.solver == AssistSolver::Spring ? "no face is painted (R_a and R_f are empty): the spring re-solve keeps the initial map"
                                                     : "no face is painted (R_a and R_f are empty): the descent only lowers the plain stretch");
  if (const DescentOptions d; o.solver == AssistSolver::Spring &&
      (o.descent.global_steps != d.global_steps || o.descent.max_sweeps != d.max_sweeps || o.descent.gradient_direction != d.gradient_direction))
    early.push_back("the spring solver does not use the descent's settings (global_steps, sweeps, direction)");
  if (o.solver == AssistSolver::Descent && o.descent.global_steps == 0 && o.descent.max_sweeps == 0)
    early.push_back("the descent has no Newton steps and no sweeps (global_steps 0, sweeps 0): the map is the initial one");
  if (o.adjust_ratio > 0 && area_share == 0) early.push_back("adjust_ratio: there are no R_a faces to adjust");
  if (o.adjust_ratio > 0 && area_share >= 1) early.push_back("adjust_ratio: every face is in R_a, there is no rest to compare with");
  if (o.adjust_ratio > 0 && !groups.empty() && faces_of[static_cast<size_t>(ungrouped)] == 0 && area_share > 0) {
    early.push_back("adjust_ratio " + std::to_string(o.adjust_ratio) +
                    " applies to the R_a faces in no group, and every R_a face is in a group: give each group its own");
    goals[static_cast<size_t>(ungrouped)] = 0;
  }
  auto ratio_of = [&](const Eigen::MatrixX2d& m) {
    UvMap map{m, initial.uv.F_uv};
    const RegionReport a = region_report(mesh, map.F_uv, initial.uv.uv, m, labels, Region::Adjust);
    return density_ratio(a.density_after, area_share);
  };
  // Per part, its density over the rest's.
  auto part_ratios = [&](const Eigen::MatrixX2d& m) {
    std::vector<double> uv_area(static_cast<size_t>(np), 0.0);
    double uv_rest = 0;
    for (int f = 0; f < nf; ++f) {
      const int i = initial.uv.F_uv(f, 0), j = initial.uv.F_uv(f, 1), k = initial.uv.F_uv(f, 2);
      const double a2 = std::abs((m(j, 0) - m(i, 0)) * (m(k, 1) - m(i, 1)) - (m(k, 0) - m(i, 0)) * (m(j, 1) - m(i, 1))) / 2;
      if (part[static_cast<size_t>(f)] >= 0) uv_area[static_cast<size_t>(part[static_cast<size_t>(f)])] += a2;
      else uv_rest += a2;
    }
    std::vector<double> out(static_cast<size_t>(np), 0.0);
    for (int p = 0; p < np; ++p)
      out[static_cast<size_t>(p)] = area[static_cast<size_t>(p)] > 0 && uv_rest > 0 && area_rest > 0
                                        ? (uv_area[static_cast<size_t>(p)] / area[static_cast<size_t>(p)]) / (uv_rest / area_rest)
                                        : 0;
    return out;
  };

  std::vector<std::string> warnings;
  Eigen::MatrixX2d uv;
  Eigen::VectorXd w;
  double strength = o.strength;
  int solves = 1;
  std::vector<double> part_strength(static_cast<size_t>(np), o.strength);
  std::optional<double> ungrouped_ratio;  // with groups: the ratio of the R_a faces in no group
  // r.iterations / r.global_steps of the solve that is returned (solve() sets them for the last one)
  auto counts = [&] { return std::make_pair(r.iterations, r.global_steps); };
  if (groups.empty()) {
    w = face_weights(mesh, conn, labels, strength, n_input_vertices);
    uv = solve(w, initial.disk_uv, warnings);
    auto best_counts = counts();
    if (o.adjust_ratio > 0 && area_share > 0 && area_share < 1) {
      // Every solve from the initial map: started from the last map, the descent would not come
      // back down and the ratio would depend on the path.
      const double goal = std::log(o.adjust_ratio);
      RatioSearch search(goal, std::log(strength), std::log(ratio_of(uv)));
      if (degenerate(uv)) search.record_degenerate(std::log(strength));
      Eigen::MatrixX2d best_uv = uv;
      Eigen::VectorXd best_w = w;
      double best_strength = strength;  // as solved (exp(log(s)) may differ from s in the last bit)
      while (solves < o.ratio_solves && std::exp(search.best_error()) - 1 > o.ratio_tolerance) {
        const std::optional<double> next = search.propose();
        if (!next) break;
        std::vector<std::string> wn;
        const double s1 = std::exp(*next);
        Eigen::VectorXd w1 = face_weights(mesh, conn, labels, s1, n_input_vertices);
        Eigen::MatrixX2d uv1 = solve(w1, initial.disk_uv, wn);
        ++solves;
        if (degenerate(uv1)) {
          search.record_degenerate(*next);
          continue;
        }
        if (search.record(*next, std::log(ratio_of(uv1))))
          best_uv = std::move(uv1), best_w = std::move(w1), warnings = wn, best_strength = s1, best_counts = counts();
      }
      uv = best_uv, w = best_w, strength = best_strength;
      std::tie(r.iterations, r.global_steps) = best_counts;
      r.ratio.requested = o.adjust_ratio;
      r.ratio.met = std::exp(search.best_error()) - 1 <= o.ratio_tolerance;
      if (!r.ratio.met)
        warnings.push_back("adjust_ratio " + std::to_string(o.adjust_ratio) + " not reached: the closest was " +
                           std::to_string(ratio_of(uv)) + " at strength " + std::to_string(strength) +
                           (search.capped() ? " (larger strengths stretch the map over 4x the initial L2 stretch)" : ""));
    } else if (o.adjust_ratio > 0) {  // asked, but there is no ratio (warned above): reported as not met
      r.ratio.requested = o.adjust_ratio;
      r.ratio.met = false;
    }
  } else {
    // Each part's weight is eq. 3.4's at strength 1 times its own strength; the parts with a
    // target search jointly: each proposes its next strength from its own 1-D search, one solve
    // serves them all, and the best solve is the one with the smallest largest error.
    const Eigen::VectorXd base = face_weights(mesh, conn, labels, 1.0, n_input_vertices);
    auto weights_of = [&](const std::vector<double>& s) {
      Eigen::VectorXd out = base;
      for (int f = 0; f < nf; ++f)
        if (part[static_cast<size_t>(f)] >= 0) out(f) *= s[static_cast<size_t>(part[static_cast<size_t>(f)])];
      return out;
    };
    w = weights_of(part_strength);
    uv = solve(w, initial.disk_uv, warnings);
    auto best_counts = counts();
    std::vector<double> ratios = part_ratios(uv);
    std::vector<int> targets;
    for (int p = 0; p < np; ++p)
      if (goals[static_cast<size_t>(p)] > 0 && faces_of[static_cast<size_t>(p)] > 0 && area_rest > 0) targets.push_back(p);
    auto error_of = [&](const std::vector<double>& rs, int p) {
      return rs[static_cast<size_t>(p)] > 0 ? std::abs(std::log(rs[static_cast<size_t>(p)]) - std::log(goals[static_cast<size_t>(p)]))
                                            : std::numeric_limits<double>::infinity();
    };
    auto worst = [&](const std::vector<double>& rs) {
      double e = 0;
      for (int p : targets) e = std::max(e, error_of(rs, p));
      return e;
    };
    // Broyden's method on F(log s) = log r - log goal over the parts with a target: one solve
    // serves all parts, and the Jacobian estimate (identity to start, one rank-1 update per
    // solve) sees how one part's strength moves the others' ratios (a part's ratio is over the
    // rest's density, which every part's strength changes). Steps are scaled to at most 2 in
    // log strength. Measured against per-part 1-D searches, which keep brackets that the
    // coupling makes stale: armadillo head 3 / belly 2 with the spring went 3.84 / 2.03 in 10
    // solves with those.
    const int k = static_cast<int>(targets.size());
    Eigen::VectorXd x(k), F(k);
    auto residual = [&](const std::vector<double>& rs, Eigen::VectorXd& out) {
      for (int t = 0; t < k; ++t)
        out(t) = std::log(std::max(rs[static_cast<size_t>(targets[static_cast<size_t>(t)])], 1e-300)) -
                 std::log(goals[static_cast<size_t>(targets[static_cast<size_t>(t)])]);
    };
    for (int t = 0; t < k; ++t) x(t) = std::log(part_strength[static_cast<size_t>(targets[static_cast<size_t>(t)])]);
    residual(ratios, F);
    Eigen::MatrixXd J = Eigen::MatrixXd::Identity(k, k);
    double best_err = worst(ratios);
    std::vector<double> best_strength = part_strength, best_ratios = ratios;
    std::vector<double> now = part_strength;
    const double lo_s = std::log(1e-6), hi_s = std::log(1e6);
    double max_step = 2;  // in log strength; halved after a degenerate solve
    while (k > 0 && solves < o.ratio_solves && std::exp(best_err) - 1 > o.ratio_tolerance) {
      Eigen::VectorXd dx = J.fullPivLu().solve(-F);
      if (!dx.allFinite()) J = Eigen::MatrixXd::Identity(k, k), dx = -F;  // a singular estimate starts over
      if (const double m = dx.cwiseAbs().maxCoeff(); m > max_step) dx *= max_step / m;
      const Eigen::VectorXd x1 = (x + dx).cwiseMax(lo_s).cwiseMin(hi_s);
      dx = x1 - x;
      if (dx.cwiseAbs().maxCoeff() < 1e-9) break;  // at the ends of the strength range
      for (int t = 0; t < k; ++t) now[static_cast<size_t>(targets[static_cast<size_t>(t)])] = std::exp(x1(t));
      std::vector<std::string> wn;
      Eigen::VectorXd w1 = weights_of(now);
      Eigen::MatrixX2d uv1 = solve(w1, initial.disk_uv, wn);
      ++solves;
      if (degenerate(uv1)) {  // no candidate: a shorter step from the same point
        max_step = dx.cwiseAbs().maxCoeff() / 2;
        continue;
      }
      ratios = part_ratios(uv1);
      Eigen::VectorXd F1(k);
      residual(ratios, F1);
      J += ((F1 - F) - J * dx) * dx.transpose() / dx.squaredNorm();
      x = x1, F = F1;
      if (const double e = worst(ratios); e < best_err)
        best_err = e, best_strength = now, best_ratios = ratios, uv = std::move(uv1), w = std::move(w1), warnings = wn,
        best_counts = counts();
    }
    std::tie(r.iterations, r.global_steps) = best_counts;
    part_strength = best_strength;
    if (faces_of[static_cast<size_t>(ungrouped)] > 0) ungrouped_ratio = best_ratios[static_cast<size_t>(ungrouped)];
    strength = part_strength[static_cast<size_t>(ungrouped)];
    r.ratio.requested = goals[static_cast<size_t>(ungrouped)];
    // Met: every target within the tolerance (no target: nothing was missed), and a global target
    // was not left without faces to apply to.
    const bool global_ignored = o.adjust_ratio > 0 && goals[static_cast<size_t>(ungrouped)] == 0;
    r.ratio.met = !global_ignored && (targets.empty() || std::exp(best_err) - 1 <= o.ratio_tolerance);
    for (int p = 0; p < np; ++p) {
      if (faces_of[static_cast<size_t>(p)] == 0 && p == ungrouped) continue;  // every R_a face is in a group
      GroupRatioReport g;
      g.name = names[static_cast<size_t>(p)];
      g.faces = static_cast<int>(faces_of[static_cast<size_t>(p)]);
      g.requested = goals[static_cast<size_t>(p)];
      g.achieved = best_ratios[static_cast<size_t>(p)];
      g.strength = part_strength[static_cast<size_t>(p)];
      g.met = g.requested == 0 || (g.faces > 0 && std::exp(error_of(best_ratios, p)) - 1 <= o.ratio_tolerance);
      if (g.requested > 0 && !g.met)
        warnings.push_back("group '" + g.name + "': adjust_ratio " + std::to_string(g.requested) + " not reached: the closest was " +
                           std::to_string(g.achieved) + " at strength " + std::to_string(g.strength));
      r.ratio.groups.push_back(std::move(g));
    }
  }
  warnings.insert(warnings.begin(), early.begin(), early.end());
  r.warnings = warnings;
  // With groups, "achieved" is what "requested" asked: the ratio of the R_a faces in no group (the
  // whole R_a's stays in density_ratio).
  r.ratio.achieved = ungrouped_ratio ? *ungrouped_ratio : area_share > 0 && area_share < 1 ? ratio_of(uv) : 0;
  r.ratio.whole = area_share > 0 && area_share < 1 ? ratio_of(uv) : 0;
  r.ratio.strength = strength;
  r.ratio.solves = solves;
  if (o.solver == AssistSolver::Spring && !spring_failed) r.spring_weights = w;  // every solve was a spring solve
  r.weighted_before = weighted_stretch(disk, initial.disk_uv, w).mesh;
  r.weighted_after = weighted_stretch(disk, uv, w).mesh;
  r.uv.uv = uv;
  r.uv.F_uv = initial.uv.F_uv;
  r.metrics = uv_metrics(mesh, r.uv);
  r.adjust = region_report(mesh, r.uv.F_uv, initial.uv.uv, uv, labels, Region::Adjust);
  r.fixed = region_report(mesh, r.uv.F_uv, initial.uv.uv, uv, labels, Region::Fixed);
  r.time_ms = ms_since(t0);
  r.options = without_callbacks(o);
  return r;
}

}  // namespace uvbrush
