#include "uvbrush/pipeline.h"

#include <array>
#include <chrono>
#include <limits>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/cut/cut_to_disk.h"
#include "uvbrush/param/boundary.h"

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

// Boundary + interior on a given disk; fills everything but the cut figures.
void map_disk(const TriMesh& mesh, const ParamOptions& o, ParamResult& r) {
  require(o.corner_candidates >= 1, "parameterize", "corner_candidates must be >= 1");
  auto t0 = std::chrono::steady_clock::now();
  const Connectivity dconn(r.disk.mesh.F, r.disk.mesh.n_vertices());

  t0 = std::chrono::steady_clock::now();
  StretchOptions so = o.stretch;
  switch (o.method) {
    case Method::Yoshizawa: break;
    case Method::Floater: so.start = WeightKind::Floater, so.max_iterations = 0; break;
    case Method::MeanValue: so.start = WeightKind::MeanValue, so.max_iterations = 0; break;
    case Method::Tutte: so.start = WeightKind::Tutte, so.max_iterations = 0; break;
  }
  ConvexMapSolver solver(r.disk.mesh, dconn, r.disk.loop, so.backend);
  const Eigen::VectorXd w0 = convex_weights(r.disk.mesh, dconn, so.start);
  r.time_ms["setup"] = ms_since(t0);

  t0 = std::chrono::steady_clock::now();
  const int candidates = o.domain == Domain::Square ? o.corner_candidates : 1;
  StretchResult best;
  best.l2_stretch = std::numeric_limits<double>::infinity();
  std::array<int, 4> previous_corners{-2, -2, -2, -2};
  for (int c = 0; c < candidates; ++c) {
    const BoundaryUv b = o.domain == Domain::Square ? square_boundary(r.disk.mesh, dconn, r.disk.loop, c)
                                                    : circle_boundary(r.disk.mesh, r.disk.loop);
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

  r.disk_uv = best.uv;
  r.weights = best.weights;
  r.l2_history = best.l2_history;
  r.iterations = best.rounds;
  r.uv.uv = best.uv;
  r.uv.F_uv = r.disk.mesh.F;
  t0 = std::chrono::steady_clock::now();
  r.metrics = uv_metrics(mesh, r.uv);
  r.time_ms["metrics"] = ms_since(t0);
}

ParamResult map_existing_disk(const TriMesh& mesh, const Connectivity& conn, const ParamOptions& o,
                              std::chrono::steady_clock::time_point t0) {
  ParamResult r;
  r.disk = disk_from_mesh(mesh, conn);
  r.time_ms["connectivity"] = ms_since(t0);
  map_disk(mesh, o, r);
  return r;
}

}  // namespace

ParamResult parameterize_disk(const TriMesh& mesh, const ParamOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  return map_existing_disk(mesh, Connectivity(mesh.F, mesh.n_vertices()), o, t0);
}

ParamResult parameterize(const TriMesh& mesh, const ParamOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const Connectivity conn(mesh.F, mesh.n_vertices());
  const bool is_disk = conn.n_components() == 1 && conn.n_boundary_loops() == 1 && conn.euler_characteristic() == 1;
  if (is_disk && o.cut.augment <= 0) return map_existing_disk(mesh, conn, o, t0);
  ParamResult r;
  r.cut = cut_to_disk(mesh, conn, o.cut);
  r.was_cut = true;
  r.disk = r.cut.disk;
  r.time_ms["cut"] = ms_since(t0);
  map_disk(mesh, o, r);
  return r;
}

}  // namespace uvbrush
