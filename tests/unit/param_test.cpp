#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "cut/cut_internal.h"
#include "uvbrush/pipeline/project.h"
#include "test_meshes.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/param/boundary.h"
#include "uvbrush/param/stretch.h"
#include "uvbrush/assist/reparam.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/cut/cut_to_disk.h"

namespace uvbrush {
namespace {

TEST(Param, PlanarGridMapsToTheSquareIsometrically) {
  // A unit-square grid: corners must land on the grid's corners and the map is the identity.
  const TriMesh g = generate_grid(12);
  for (Method m : {Method::Yoshizawa, Method::Floater, Method::MeanValue, Method::Tutte}) {
    const ParamResult r = parameterize_disk(g, {.method = m});
    EXPECT_NEAR(r.metrics.l2_stretch, 1.0, 1e-9) << to_string(m);
    EXPECT_EQ(r.metrics.flipped, 0);
    if (m != Method::Tutte) {  // Tutte has no linear precision
      for (int v = 0; v < g.n_vertices(); ++v) {
        EXPECT_NEAR(r.uv.uv(v, 0), g.V(v, 0), 1e-10);
        EXPECT_NEAR(r.uv.uv(v, 1), g.V(v, 1), 1e-10);
      }
    }
  }
}

TEST(Param, FloaterAndMeanValueReproduceAPlanarMeshWithItsOwnBoundary) {
  TriMesh g = generate_grid(8);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> jitter(-0.02, 0.02);
  const Connectivity conn(g.F, g.n_vertices());
  for (int v = 0; v < g.n_vertices(); ++v)
    if (!conn.is_boundary_vertex(v)) g.V(v, 0) += jitter(rng), g.V(v, 1) += jitter(rng);
  const std::vector<int>& loop = conn.boundary_loops()[0];
  Eigen::MatrixX2d b(loop.size(), 2);
  for (size_t i = 0; i < loop.size(); ++i) b.row(i) = g.V.row(loop[i]).leftCols(2);
  for (WeightKind k : {WeightKind::Floater, WeightKind::MeanValue}) {
    const StretchResult r = minimize_stretch(g, conn, loop, b, {.start = k, .max_iterations = 0});
    EXPECT_NEAR((r.uv - g.V.leftCols(2)).cwiseAbs().maxCoeff(), 0.0, 1e-10) << to_string(k);
    EXPECT_LE(r.max_residual, 1e-10);
  }
  // Yoshizawa stops at once on an isometric map and returns it.
  const StretchResult y = minimize_stretch(g, conn, loop, b, {.start = WeightKind::Floater});
  EXPECT_EQ(y.accepted_rounds, 0);
  EXPECT_NEAR(y.l2_stretch, 1.0, 1e-9);
}

TEST(Param, NonDiskGetsAClearError) {
  try {
    parameterize_disk(generate_torus(12));
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("genus 1"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("0 loop(s)"));
  }
}

class SharedDisks : public ::testing::TestWithParam<const char*> {};

TEST_P(SharedDisks, EveryMethodIsFlipFreeAndYoshizawaBeatsFloater) {
  UVBRUSH_LOAD_SHARED(in, GetParam());
  double floater_l2 = 0;
  for (Method m : {Method::Floater, Method::MeanValue, Method::Tutte, Method::Yoshizawa}) {
    const ParamResult r = parameterize_disk(in.mesh, {.method = m});
    EXPECT_EQ(r.metrics.flipped, 0) << to_string(m);
    EXPECT_EQ(r.metrics.degenerate_uv, 0) << to_string(m);
    EXPECT_EQ(r.chords_on_a_side, 0);
    EXPECT_GE(r.uv.uv.minCoeff(), 0.0);
    EXPECT_LE(r.uv.uv.maxCoeff(), 1.0);
    if (m == Method::Floater) floater_l2 = r.metrics.l2_stretch;
    if (m == Method::Yoshizawa) {
      EXPECT_LT(r.metrics.l2_stretch, floater_l2);
      for (size_t i = 1; i < r.l2_history.size(); ++i) EXPECT_LT(r.l2_history[i], r.l2_history[i - 1]);
      EXPECT_NEAR(r.metrics.l2_stretch, r.l2_history.back(), 1e-9);  // optimiser agrees with metrics
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Disks, SharedDisks, ::testing::Values("camelhead.off", "face.obj", "lilium.obj"),
                         [](const auto& info) { return std::string(info.param).substr(0, std::string(info.param).find('.')); });

TEST(Param, LiliumRegressionAndDeterminism) {
  UVBRUSH_LOAD_SHARED(in, "lilium.obj");
  const ParamResult a = parameterize_disk(in.mesh);
  const ParamResult b = parameterize_disk(in.mesh);
  EXPECT_TRUE(a.uv.uv == b.uv.uv);  // bit-identical
  EXPECT_LT(a.metrics.l2_stretch, 1.03);  // measured 1.018; CGAL's iterative authalic: 1.133
}

TEST(Param, SolverBackendsAgree) {
  UVBRUSH_LOAD_SHARED(in, "lilium.obj");
  ParamOptions o;
  o.stretch.max_iterations = 3;
  const ParamResult u = parameterize_disk(in.mesh, o);
  o.stretch.backend = LuBackend::Klu;
  const ParamResult k = parameterize_disk(in.mesh, o);
  o.stretch.backend = LuBackend::EigenLu;
  const ParamResult e = parameterize_disk(in.mesh, o);
  EXPECT_LT((u.uv.uv - k.uv.uv).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((u.uv.uv - e.uv.uv).cwiseAbs().maxCoeff(), 1e-9);
}

// Auto picks the dense LU below kAutoDenseRows unknowns: the same map as KLU.
TEST(Param, DenseBackendAgreesOnSmallCharts) {
  const TriMesh grid = generate_grid(6);  // 25 interior vertices
  ParamOptions o;
  const ParamResult d = parameterize_disk(grid, o);
  o.stretch.backend = LuBackend::Klu;
  const ParamResult k = parameterize_disk(grid, o);
  EXPECT_LT((d.uv.uv - k.uv.uv).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(d.iterations, k.iterations);
  // Asked for on a system it cannot hold (n^2 values), it says so instead of allocating.
  o.stretch.backend = LuBackend::Dense;
  EXPECT_THAT([&] { parameterize_disk(generate_grid(80), o); },
              testing::ThrowsMessage<InvalidInput>(testing::HasSubstr("at most 5000 unknowns")));
  // Forced on a mid-sized chart it agrees too (no false singularity from an underflowing determinant).
  const TriMesh mid = generate_grid(40);
  const ParamResult dm = parameterize_disk(mid, o);
  o.stretch.backend = LuBackend::Klu;
  EXPECT_LT((dm.uv.uv - parameterize_disk(mid, o).uv.uv).cwiseAbs().maxCoeff(), 1e-10);
}

// The cut hands its disk's mean-value factorisation to the square map (UMFPACK stash): the map
// is the one a fresh solver computes.
TEST(Param, ReusedCutFactorisationGivesTheSameMap) {
  const TriMesh torus = generate_torus(120);  // 7200 vertices: UMFPACK
  const Connectivity conn(torus.F, torus.n_vertices());
  std::shared_ptr<PreparedConvexMap> prepared;
  const CutResult cut = detail::cut_to_disk(torus, conn, detail::effective_cut_options({}), &prepared);
  ASSERT_TRUE(prepared) << "augmentation kept the first cut, so its system should be handed on";
  const ParamResult a = detail::parameterize(torus, {}, &cut, prepared.get()), b = parameterize(torus, {}, &cut);
  EXPECT_EQ(a.metrics.l2_stretch, b.metrics.l2_stretch);
  EXPECT_LT((a.uv.uv - b.uv.uv).cwiseAbs().maxCoeff(), 1e-13);
  // The Project hands it on too and keeps no solver in any result: the same map again.
  // (A Project's own cut may also be mapped untightened: compare with the same rule.)
  const ParamResult c = detail::parameterize(torus, {}, &cut, nullptr, true);
  Project project(torus);
  EXPECT_EQ(project.map()->metrics.l2_stretch, c.metrics.l2_stretch);
}

// An augmented cut hands on its last trial's analysed system (its order restricted from the
// first disk's) and CutResult::disk_order: a map it serves and a map on a fresh solver are the
// same map to the bit, and so are a Project's second map and a fresh Project's first.
TEST(Param, AMapOfAnAugmentedCutDoesNotDependOnWhoServesIt) {
  UVBRUSH_LOAD_SHARED(in, "bumpy-cube.obj");
  const TriMesh mesh = prepare_mesh(in.mesh).mesh;
  const Connectivity conn(mesh.F, mesh.n_vertices());
  std::shared_ptr<PreparedConvexMap> prepared;
  const CutResult cut = detail::cut_to_disk(mesh, conn, detail::effective_cut_options({}), &prepared);
  ASSERT_GT(cut.augment_iterations, 0) << "bumpy-cube's cut grows: the case under test";
  ASSERT_TRUE(prepared) << "the last accepted trial's system is handed on";
  EXPECT_EQ(static_cast<int>(cut.disk_order.size()), prepared->solver ? static_cast<int>(prepared->solver->vertex_order().size()) : -1);
  const ParamResult a = detail::parameterize(mesh, {}, &cut, prepared.get());
  const ParamResult b = detail::parameterize(mesh, {}, &cut, nullptr);
  EXPECT_EQ(a.metrics.l2_stretch, b.metrics.l2_stretch);
  EXPECT_EQ(a.metrics.linf_stretch, b.metrics.linf_stretch);
  EXPECT_TRUE(a.uv.uv == b.uv.uv);
  Project first(mesh);
  first.map({.grid = 257});
  const auto second = first.map({.grid = 129});
  Project fresh(mesh);
  const auto only = fresh.map({.grid = 129});
  EXPECT_EQ(second->metrics.l2_stretch, only->metrics.l2_stretch);
  EXPECT_EQ(second->metrics.linf_stretch, only->metrics.linf_stretch);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TriMesh from_text(const std::string& obj) { return io::parse_obj(obj).mesh; }

TEST(Numerics, TinyMeshesGiveAMapOrAClearRefusal) {
  const TriMesh one = from_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  try {
    parameterize(one);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("square needs at least 4"));
    EXPECT_EQ(e.hint, Hint::CircleDomain);  // the front ends name their own control
  }
  const ParamResult c = parameterize(one, {.domain = Domain::Circle});
  EXPECT_TRUE(c.uv.uv.allFinite());
  EXPECT_EQ(c.metrics.flipped, 0);
  const ParamResult strip = parameterize(from_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n"));
  EXPECT_NEAR(strip.metrics.l2_stretch, 1.0, 1e-12);
  // a duplicated face (an edge with three faces) is dropped, or refused with that repair off
  const TriMesh dup = from_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\nf 2 4 3\n");
  const RepairResult dropped = prepare_mesh(dup);
  EXPECT_EQ(dropped.mesh.n_faces(), 2);
  ASSERT_EQ(dropped.records.size(), 1u);
  EXPECT_EQ(dropped.records[0].kind, "duplicate_face");
  EXPECT_EQ(dropped.records[0].where, std::vector<int>{2});
  EXPECT_THROW(prepare_mesh(dup, {.drop_degenerate = false, .split_nonmanifold = false}), InvalidInput);
}

TEST(Numerics, HugeTinyAndSliverInputsStayFinite) {
  const TriMesh g = generate_grid(6);
  const double base = parameterize(g).metrics.l2_stretch;
  for (double s : {1e8, 1e-8}) {
    TriMesh m = g;
    m.V *= s;
    const ParamResult r = parameterize(m);
    EXPECT_TRUE(r.uv.uv.allFinite());
    EXPECT_NEAR(r.metrics.l2_stretch, base, 1e-9) << s;
  }
  // a 1e-12-area sliver next to a fat triangle
  const ParamResult sliver = parameterize(
      from_text("v 0 0 0\nv 1 0 0\nv 0.5 1e-12 0\nv 0.5 -1 0\nv 0.5 1 0\nf 1 2 3\nf 1 4 2\nf 1 3 5\nf 3 2 5\n"));
  EXPECT_TRUE(sliver.uv.uv.allFinite());
  EXPECT_EQ(sliver.metrics.flipped, 0);
  EXPECT_EQ(sliver.metrics.degenerate_uv, 0);
}


// A convex n-gon triangulated as a fan from vertex 0: every vertex is on the boundary and every
// fan edge is a chord, so the corners must sit next to the apex.
TriMesh fan_polygon(int n) {
  TriMesh m;
  m.V.resize(n, 3);
  for (int i = 0; i < n; ++i) m.V.row(i) << std::cos(2 * M_PI * i / n), std::sin(2 * M_PI * i / n), 0;
  m.F.resize(n - 2, 3);
  for (int i = 1; i + 1 < n; ++i) m.F.row(i - 1) << 0, i, i + 1;
  return m;
}

TEST(Numerics, FanPolygonsFindTheirChordFreeCorners) {
  // Issue 19 item 8: a 1000-gon ran 50 s in the corner search, then folded (exit 5).
  for (int n : {1000, 10000}) {
    const ParamResult r = parameterize(fan_polygon(n));
    EXPECT_EQ(r.inserted_vertices, 0) << n;
    EXPECT_EQ(r.chords_on_a_side, 0) << n;
    EXPECT_EQ(r.metrics.flipped, 0) << n;
    EXPECT_EQ(r.metrics.degenerate_uv, 0) << n;
    EXPECT_LT(r.metrics.l2_stretch, 1.4) << n;
  }
}

TEST(Numerics, PlainDiskChordsNoPlacementAvoidsAreSplit) {
  // A decagon with an ear at every odd vertex: each ear's chord needs a corner at its tip, five
  // corners in all, so no placement is chord-free and the chords are split (R4).
  TriMesh m;
  m.V.resize(10, 3);
  for (int i = 0; i < 10; ++i) m.V.row(i) << std::cos(M_PI * i / 5), std::sin(M_PI * i / 5), 0;
  m.F.resize(8, 3);
  for (int i = 0; i < 5; ++i) m.F.row(i) << 2 * i, 2 * i + 1, (2 * i + 2) % 10;
  m.F.row(5) << 0, 2, 4;
  m.F.row(6) << 0, 4, 6;
  m.F.row(7) << 0, 6, 8;
  const ParamResult r = parameterize(m);
  EXPECT_GT(r.inserted_vertices, 0);
  EXPECT_EQ(r.mesh.n_vertices(), 10 + r.inserted_vertices);
  EXPECT_EQ(r.metrics.flipped, 0);
  EXPECT_EQ(r.metrics.degenerate_uv, 0);
  EXPECT_EQ(static_cast<int>(r.face_parent.size()), r.mesh.n_faces());
  try {
    parameterize(m, {.allow_insertion = false});
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.hint, Hint::AllowInsertion);
    EXPECT_THAT(e.what(), ::testing::HasSubstr("chord"));
  }
  // The search is cancellable: a throwing progress callback stops it.
  ParamOptions o;
  o.on_progress = [](const std::string& stage, double) {
    if (stage == "boundary") throw std::runtime_error("cancelled in the corner search");
  };
  EXPECT_THROW(parameterize(fan_polygon(2000), o), std::runtime_error);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

// Issue 21: Yoshizawa's reweighting stalls above the L2 minimum of its border (halftunnel 1.193
// and rocker-arm 1.362 against CGAL's iterative authalic 1.186 / 1.358 on the same border); the
// Newton polish goes below, keeps every triangle, and hands over weights that reproduce the map.
TEST(Polish, NewtonStepsLowerL2BelowTheReweightingsStallAndTheWeightsReproduceTheMap) {
  for (const char* name : {"halftunnel.off", "rocker-arm.obj"}) {
    SCOPED_TRACE(name);
    UVBRUSH_LOAD_SHARED(in, name);
    const ParamResult p = parameterize(in.mesh);
    const Connectivity conn(p.disk.mesh.F, p.disk.mesh.n_vertices());
    Eigen::MatrixX2d border(static_cast<Eigen::Index>(p.disk.loop.size()), 2);
    for (size_t i = 0; i < p.disk.loop.size(); ++i) border.row(static_cast<Eigen::Index>(i)) = p.disk_uv.row(p.disk.loop[i]);
    StretchOptions off;
    off.polish_steps = 0;
    const StretchResult plain = minimize_stretch(p.disk.mesh, conn, p.disk.loop, border, off);
    const StretchResult polished = minimize_stretch(p.disk.mesh, conn, p.disk.loop, border);
    EXPECT_EQ(polished.polish_steps, 2);
    EXPECT_DOUBLE_EQ(polished.l2_before_polish, plain.l2_stretch);
    EXPECT_LT(polished.l2_stretch, plain.l2_stretch * 0.97) << "two Newton steps gain at least 3 %";
    EXPECT_LT(polished.l2_stretch, std::string(name) == "halftunnel.off" ? 1.186 : 1.358) << "below CGAL's iterative authalic";
    EXPECT_EQ(count_invalid_faces(p.disk.mesh, polished.uv), 0);
    for (int w : p.disk.loop) EXPECT_EQ(polished.uv.row(w), plain.uv.row(w)) << "the border stays";
    // The pipeline's map is the polished one, and its spring constants give it back.
    EXPECT_NEAR(p.metrics.l2_stretch, polished.l2_stretch, 1e-9);
    EXPECT_EQ(p.polish_steps, 2);
    ConvexMapSolver solver(p.disk.mesh, conn, p.disk.loop);
    const Eigen::MatrixX2d again = solver.solve(p.weights, border);
    EXPECT_LT((again - p.disk_uv).cwiseAbs().maxCoeff(), 1e-9);
    // Above polish_max_vertices no polish, but the same kind of spring constants (a map read back
    // gets these too): they give the reweighted map back.
    StretchOptions capped;
    capped.polish_max_vertices = 10;
    const StretchResult big = minimize_stretch(p.disk.mesh, conn, p.disk.loop, border, capped);
    EXPECT_EQ(big.polish_steps, 0);
    EXPECT_DOUBLE_EQ(big.l2_stretch, plain.l2_stretch);
    EXPECT_LT((solver.solve(big.weights, border) - big.uv).cwiseAbs().maxCoeff(), 1e-9);
  }
}

// The polish's Newton systems with a given elimination order and under 2000 movable vertices are
// Eigen's simplicial Cholesky of the permuted matrix, the others the multifrontal L L' (with AMD,
// or with the given order above 2000): the same steps to round-off, on a disk below the switch
// (halftunnel) and above it (bunny).
TEST(Polish, GivenOrderSimplicialStepsEqualTheMultifrontalOnes) {
  for (const char* name : {"halftunnel.off", "bunny.off"}) {
    SCOPED_TRACE(name);
    UVBRUSH_LOAD_SHARED(in, name);
    ParamOptions po;
    po.stretch.polish_steps = 0;
    const ParamResult p = parameterize(in.mesh, po);
    const Connectivity conn(p.disk.mesh.F, p.disk.mesh.n_vertices());
    ConvexMapSolver solver(p.disk.mesh, conn, p.disk.loop);
    DescentOptions d;
    d.global_steps = 2;
    d.max_sweeps = d.fallback_sweeps = 0;
    d.relative_tolerance = 0;
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(p.disk.mesh.n_faces());
    const std::vector<Region> none(static_cast<size_t>(p.disk.mesh.n_faces()), Region::None);
    const DescentResult amd = descent_reparameterize(p.disk.mesh, conn, p.disk_uv, ones, none, d);
    d.elimination_order = solver.vertex_order();
    ASSERT_FALSE(d.elimination_order.empty()) << "KLU and the multifrontal LU report their order";
    const DescentResult given = descent_reparameterize(p.disk.mesh, conn, p.disk_uv, ones, none, d);
    const bool small = std::string(name) == "halftunnel.off";
    EXPECT_FALSE(amd.simplicial_newton) << "no order given, above 48 vertices: multifrontal with AMD";
    EXPECT_EQ(given.simplicial_newton, small);
    EXPECT_EQ(amd.global_steps, 2);
    EXPECT_EQ(given.global_steps, 2);
    EXPECT_LT(given.energy_after, amd.energy_before * 0.99);
    EXPECT_NEAR(given.energy_after, amd.energy_after, 1e-9 * amd.energy_after);
    EXPECT_LT((given.uv - amd.uv).cwiseAbs().maxCoeff(), 1e-9);
    // An order that misses a movable vertex or repeats one is not used: AMD again, to the bit.
    std::vector<int> order = d.elimination_order;
    d.elimination_order.pop_back();
    const DescentResult short_order = descent_reparameterize(p.disk.mesh, conn, p.disk_uv, ones, none, d);
    EXPECT_FALSE(short_order.simplicial_newton);
    EXPECT_TRUE(short_order.uv == amd.uv);
    order.back() = order.front();
    d.elimination_order = order;
    const DescentResult repeated = descent_reparameterize(p.disk.mesh, conn, p.disk_uv, ones, none, d);
    EXPECT_FALSE(repeated.simplicial_newton);
    EXPECT_TRUE(repeated.uv == amd.uv);
  }
}

TEST(Polish, ReproducingWeightsGiveBackAnyFlipFreeMapAndAreOffForPlainMaps) {
  const TriMesh sphere = generate_sphere(4);
  ParamOptions o;
  o.method = Method::Floater;
  const ParamResult p = parameterize(sphere, o);
  EXPECT_EQ(p.polish_steps, 0) << "a plain convex-combination map stays one";
  const Connectivity conn(p.disk.mesh.F, p.disk.mesh.n_vertices());
  const Eigen::VectorXd w = reproducing_weights(p.disk.mesh, conn, p.disk_uv);
  for (int h = 0; h < conn.n_halfedges(); ++h)
    if (!conn.is_boundary_vertex(conn.from(h))) {
      EXPECT_GT(w(h), 0);
    }
  Eigen::MatrixX2d border(static_cast<Eigen::Index>(p.disk.loop.size()), 2);
  for (size_t i = 0; i < p.disk.loop.size(); ++i) border.row(static_cast<Eigen::Index>(i)) = p.disk_uv.row(p.disk.loop[i]);
  ConvexMapSolver solver(p.disk.mesh, conn, p.disk.loop);
  EXPECT_LT((solver.solve(w, border) - p.disk_uv).cwiseAbs().maxCoeff(), 1e-10);
}

// The half-angle identities near a straight angle: a flat fan whose first angle is pi - gap. The
// form (|d||e| + d.e) alone loses its digits there (relative error ~ eps / gap^2: 1e-3 at a gap of
// 1e-6), the obtuse form keeps them: the weights give the centre back to round-off.
TEST(Polish, ReproducingWeightsKeepTheirDigitsNearAStraightAngle) {
  for (double gap : {1e-3, 1e-5, 1e-6}) {
    SCOPED_TRACE(gap);
    TriMesh fan;
    const double pi = std::numbers::pi;
    const double at[4] = {0.0, pi - gap, pi + 0.7, 1.6 * pi};
    const double radius[4] = {1.0, 0.7, 1.3, 0.9};
    fan.V = Eigen::MatrixX3d::Zero(5, 3);
    for (int k = 0; k < 4; ++k) fan.V.row(k + 1) << radius[k] * std::cos(at[k]), radius[k] * std::sin(at[k]), 0.0;
    fan.F.resize(4, 3);
    fan.F << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1;
    const Connectivity conn(fan.F, fan.n_vertices());
    const Eigen::MatrixX2d uv = fan.V.leftCols<2>();
    const Eigen::VectorXd w = reproducing_weights(fan, conn, uv);
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    double scale = 0;
    for (int h : conn.outgoing(0)) {
      EXPECT_GT(w(h), 0);
      const Eigen::Vector2d d = uv.row(conn.to(h)) - uv.row(0);
      sum += w(h) * d;
      scale += w(h) * d.norm();
    }
    EXPECT_LT(sum.norm(), 1e-12 * scale);
  }
}

}  // namespace
}  // namespace uvbrush
