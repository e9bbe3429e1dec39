#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cctype>
#include <random>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "uvbrush/remesh/requantize.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/metrics/triangle_bvh.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/remesh/geometry_image.h"

namespace uvbrush {
namespace {

void expect_closed_with_genus(const TriMesh& m, int genus, const std::string& tag) {
  const MeshReport r = validate(m);
  EXPECT_TRUE(r.manifold) << tag << (r.problems.empty() ? "" : ": " + r.problems[0].message);
  EXPECT_EQ(r.components, 1) << tag;
  ASSERT_TRUE(r.boundary_loops.has_value()) << tag;
  EXPECT_EQ(*r.boundary_loops, 0) << tag;
  EXPECT_EQ(*r.genus, genus) << tag;
  EXPECT_EQ(*r.euler_characteristic, 2 - 2 * genus) << tag;
}

TEST(Remesh, RawCountsAreTheThesisCounts) {
  const TriMesh cube = generate_cube(10);
  for (int n : {23, 32, 45, 64}) {
    const ParamResult p = parameterize(cube, {.grid = n});
    const RemeshResult r = remesh_geometry_image(p.mesh, p.uv, n);
    EXPECT_EQ(r.raw.n_vertices(), n * n);
    EXPECT_EQ(r.raw.n_faces(), 2 * (n - 1) * (n - 1));
    EXPECT_EQ(r.image.fallback_samples, 0);
    expect_closed_with_genus(r.stitched, 0, "cube n=" + std::to_string(n));
  }
}

TEST(Remesh, GridThatDoesNotMatchTheQuantumIsRefusedWithAHint) {
  const ParamResult p = parameterize(generate_cube(8), {.grid = 33});
  try {
    remesh_geometry_image(p.mesh, p.uv, 23);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("re-quantise"));
    EXPECT_THAT(e.what(), ::testing::Not(::testing::HasSubstr("--")));  // core names no CLI flag
  }
  // A multiple of the quantum is fine: G = 32 divides 64.
  EXPECT_NO_THROW(remesh_geometry_image(p.mesh, p.uv, 65));
  // The rule lives in GridSupport: 65 and 129 exact, 23 re-quantised, 1 out of range.
  const GridSupport g = grid_support(p.mesh, p.uv);
  EXPECT_EQ(32 % g.quantum, 0);
  EXPECT_EQ(g.fit(65), GridFit::Exact);
  EXPECT_EQ(g.fit(129), GridFit::Exact);
  EXPECT_EQ(g.fit(23), GridFit::Requantize);
  EXPECT_THROW(g.fit(1), InvalidInput);
  if (g.min_grid > 2) {
    EXPECT_EQ(g.fit(g.min_grid - 1), GridFit::TooCoarse);
  }
}

// ALGORITHMS.md 7.3: identity when the quantum fits, else nodes on the new grid, mates mirrored,
// flip-free, and a watertight remesh of the input genus.
TEST(Requantize, IdentityWhenItFitsAndAWatertightMapOtherwise) {
  const ParamResult p = parameterize(generate_torus(24), {.grid = 65});
  const RequantizeResult same = requantize_square_map(p.mesh, p.uv, 129);
  EXPECT_FALSE(same.changed);
  EXPECT_EQ(same.max_uv_displacement, 0);
  EXPECT_EQ((same.uv.uv - p.uv.uv).cwiseAbs().maxCoeff(), 0);
  for (int n : {9, 23, 32, 45, 100}) {
    const RequantizeResult q = requantize_square_map(p.mesh, p.uv, n);
    EXPECT_TRUE(q.changed) << n;
    EXPECT_GT(q.max_uv_displacement, 0) << n;
    EXPECT_LT(q.max_uv_displacement, 0.2) << n;
    EXPECT_EQ(uv_metrics(p.mesh, q.uv).flipped, 0) << n;
    EXPECT_EQ(grid_support(p.mesh, q.uv).fit(n), GridFit::Exact) << n;  // every node on the n-grid now
    const RemeshResult r = remesh_geometry_image(p.mesh, q.uv, n);
    expect_closed_with_genus(r.stitched, 1, "torus at n = " + std::to_string(n));
  }
  // Too coarse: fewer intervals per side than cut-paths on a side.
  const GridSupport g = grid_support(p.mesh, p.uv);
  if (g.min_grid > 2) {
    EXPECT_THAT([&] { requantize_square_map(p.mesh, p.uv, g.min_grid - 1); },
                ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("too coarse")));
  }
}

// The Project serves every size from one map: `param` defaults then any grid.
class SharedRequantize : public ::testing::TestWithParam<std::pair<const char*, int>> {};

TEST_P(SharedRequantize, OneMapServesEveryGrid) {
  UVBRUSH_LOAD_SHARED(in, GetParam().first);
  Project project(in.mesh);
  project.map();
  for (int n : {23, 32, 45, 64, 65, 100, 129, 257}) {
    const auto r = project.remesh(MapSlot::Initial, {.grid = n, .evaluate = false});
    EXPECT_EQ(r->remesh.raw.n_faces(), 2 * (n - 1) * (n - 1));
    expect_closed_with_genus(r->remesh.stitched, GetParam().second, std::string(GetParam().first) + " n=" + std::to_string(n));
    if (n == 257) {
      EXPECT_EQ(r->fit, GridFit::Exact);
      EXPECT_EQ(r->max_uv_displacement, 0);
    } else if (r->fit == GridFit::Requantize) {
      EXPECT_GT(r->max_uv_displacement, 0);
      // 22 intervals for a 3holes cut of 30 paths move a node by up to 0.142 (measured); 0.1 from n = 32
      EXPECT_LT(r->max_uv_displacement, n < 32 ? 0.2 : 0.1) << n;
    }
  }
}

// A size whose remesh cannot fit in memory is refused before any of it is spent (n = 5000 was
// killed by the kernel at 23.6 GB on this 24 GB machine).
TEST(Remesh, SizeThatCannotFitInMemoryIsRefusedFirst) {
  std::ifstream meminfo("/proc/meminfo");
  std::string key, unit;
  double kb = 0, available = 0;
  while (meminfo >> key >> kb >> unit)
    if (key == "MemAvailable:") available = kb * 1024;
  if (available <= 0 || available > 80e9) GTEST_SKIP() << "needs /proc/meminfo and under 80 GB available";
  Project project(generate_cube(4));
  project.map();
  EXPECT_THAT([&] { project.remesh(MapSlot::Initial, {.grid = kMaxGrid}); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("GB of memory")));
  const std::string dir = test::temp_dir("remesh-memory");
  ASSERT_EQ(test::run(test::cli_path() + " generate cube --n 4 -o " + dir + "/c.obj > /dev/null 2>&1"), 0);
  ASSERT_EQ(test::run(test::cli_path() + " param " + dir + "/c.obj -o " + dir + "/m.obj > /dev/null 2>&1"), 0);
  std::string err;
  EXPECT_EQ(test::run(test::cli_path() + " remesh " + dir + "/m.obj --grid 8193 -o " + dir + "/r.obj 2>&1", &err), 3);
  EXPECT_THAT(err, ::testing::HasSubstr("more than the"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/r.obj"));
}

// A spring map at a size it does not fit is solved again on the initial map re-quantised for
// that size (same weights, rounds and R_f): it matches the spring map of a map built for the size,
// where re-embedding the 257-map put fandisk's Hausdorff max at n = 45 6.3 % above it. The
// descent's map (no linear solve to repeat) is re-embedded.
TEST(Requantize, SpringMapIsSolvedAgainOnTheRequantisedInitialMap) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  RegionSets sets;
  auto spring_remesh = [&](int built_for, int n) {
    Project project(in.mesh);
    ParamOptions po;
    po.grid = built_for;
    project.map(po);
    sets.adjust = project.sharp_faces(30);
    sets.fixed = project.sphere_faces({2.6, 15, -0.9}, 1.5);
    project.assist(sets, {.solver = AssistSolver::Spring});
    return project.remesh(MapSlot::Spring, {.grid = n}, sets);
  };
  const auto one = spring_remesh(257, 45), per = spring_remesh(45, 45);
  EXPECT_EQ(one->requantized_by, "spring re-solve");
  EXPECT_EQ(one->fit, GridFit::Requantize);
  for (const std::string& w : one->warnings) EXPECT_THAT(w, ::testing::HasSubstr("shortened"));  // R_f's constraints, as in assist()
  EXPECT_EQ(per->requantized_by, "");
  EXPECT_EQ(per->max_uv_displacement, 0);
  expect_closed_with_genus(one->remesh.stitched, 0, "spring n=45");
  ASSERT_TRUE(one->hausdorff && per->hausdorff && one->hausdorff_adjust && per->hausdorff_adjust);
  std::cout << "[fandisk spring, n = 45] one 257-map: max " << one->hausdorff->max << " mean " << one->hausdorff->mean
            << "; map built for 45: max " << per->hausdorff->max << " mean " << per->hausdorff->mean << "\n";
  EXPECT_NEAR(one->hausdorff->max / per->hausdorff->max, 1.0, 0.05);
  EXPECT_NEAR(one->hausdorff->mean / per->hausdorff->mean, 1.0, 0.02);
  EXPECT_NEAR(one->hausdorff_adjust->mean / per->hausdorff_adjust->mean, 1.0, 0.02);
  // Without R_f the re-embedding is measurably off (0.1167 against 0.1098): the re-solve is not.
  sets.fixed.clear();
  auto spring_free = [&](int built_for) {
    Project project(in.mesh);
    ParamOptions po;
    po.grid = built_for;
    project.map(po);
    project.assist(sets, {.solver = AssistSolver::Spring});
    return project.remesh(MapSlot::Spring, {.grid = 45}, sets);
  };
  const auto free_one = spring_free(257), free_per = spring_free(45);
  EXPECT_EQ(free_one->requantized_by, "spring re-solve");
  std::cout << "[fandisk spring without R_f, n = 45] one 257-map: max " << free_one->hausdorff->max << "; built for 45: "
            << free_per->hausdorff->max << "\n";
  EXPECT_NEAR(free_one->hausdorff->max / free_per->hausdorff->max, 1.0, 0.02);
  // The descent's map is re-embedded; the initial map too; an exact size needs neither.
  Project project(in.mesh);
  project.map();
  project.assist(sets);
  EXPECT_EQ(project.remesh(MapSlot::Descent, {.grid = 45, .evaluate = false})->requantized_by, "re-embedding");
  EXPECT_EQ(project.remesh(MapSlot::Initial, {.grid = 45, .evaluate = false})->requantized_by, "re-embedding");
  EXPECT_EQ(project.remesh(MapSlot::Descent, {.grid = 257, .evaluate = false})->requantized_by, "");
}

INSTANTIATE_TEST_SUITE_P(Meshes, SharedRequantize,
                         ::testing::Values(std::pair{"fandisk.obj", 0}, std::pair{"rocker-arm.obj", 1},
                                           std::pair{"3holes.off", 3}),
                         [](const auto& info) {
                           std::string s = info.param.first;
                           return s.substr(0, s.find_first_of(".-"));
                         });

TEST(Remesh, PlanarSquareWithIdentityMapIsReproduced) {
  const TriMesh g = generate_grid(8);
  const ParamResult p = parameterize_disk(g);
  const RemeshResult r = remesh_geometry_image(p.mesh, p.uv, 17);
  for (int j = 0; j < 17; ++j)
    for (int i = 0; i < 17; ++i) {
      EXPECT_NEAR(r.image.positions(j * 17 + i, 0), i / 16.0, 1e-12);
      EXPECT_NEAR(r.image.positions(j * 17 + i, 1), j / 16.0, 1e-12);
    }
  const HausdorffResult h = hausdorff(g, r.stitched);
  EXPECT_LT(h.max, 1e-12);
  EXPECT_EQ(*validate(r.stitched).boundary_loops, 1);
}

class SharedRemesh : public ::testing::TestWithParam<std::pair<const char*, int>> {};

TEST_P(SharedRemesh, ClosedManifoldWithTheInputGenusAt64) {
  UVBRUSH_LOAD_SHARED(in, GetParam().first);
  const ParamResult p = parameterize(in.mesh, {.grid = 64});
  const RemeshResult r = remesh_geometry_image(p.mesh, p.uv, 64);
  EXPECT_EQ(r.raw.n_faces(), 7938);
  expect_closed_with_genus(r.stitched, GetParam().second, GetParam().first);
}

INSTANTIATE_TEST_SUITE_P(Meshes, SharedRemesh,
                         ::testing::Values(std::pair{"fandisk.obj", 0}, std::pair{"rocker-arm.obj", 1},
                                           std::pair{"3holes.off", 3}, std::pair{"fertility.off", 4},
                                           std::pair{"bunny.off", 0}),
                         [](const auto& info) {
                           std::string s = info.param.first;
                           return s.substr(0, s.find_first_of(".-"));
                         });

TEST(Remesh, OpenMeshKeepsItsBoundaryLoops) {
  UVBRUSH_LOAD_SHARED(in, "halftunnel.off");
  const ParamResult p = parameterize(in.mesh, {.grid = 64});
  const RemeshResult r = remesh_geometry_image(p.mesh, p.uv, 64);
  const MeshReport rep = validate(r.stitched);
  EXPECT_TRUE(rep.manifold);
  EXPECT_EQ(*rep.boundary_loops, 3);
}

TEST(Hausdorff, Identities) {
  const TriMesh s = generate_sphere(6);
  EXPECT_LT(hausdorff(s, s).max, 1e-12);
  TriMesh a = generate_grid(4), b = generate_grid(7);
  b.V.col(2).array() += 0.25;  // parallel unit squares at distance 0.25
  const HausdorffResult h = hausdorff(a, b);
  EXPECT_NEAR(h.a_to_b.max, 0.25, 1e-12);
  EXPECT_NEAR(h.a_to_b.mean, 0.25, 1e-12);
  EXPECT_NEAR(h.b_to_a.max, 0.25, 1e-12);
  EXPECT_NEAR(h.b_to_a.mean, 0.25, 1e-12);
  const HausdorffResult ab = hausdorff(generate_sphere(4), generate_sphere(7)), ba = hausdorff(generate_sphere(7), generate_sphere(4));
  EXPECT_NEAR(ab.max, ba.max, 1e-12);
  // the same surface, finer: a subdivided grid
  EXPECT_LT(hausdorff(generate_grid(3), generate_grid(9)).max, 1e-12);
  // deterministic for a seed
  EXPECT_EQ(hausdorff(generate_sphere(4), generate_sphere(7)).mean, ab.mean);
  HausdorffOptions bad;
  bad.faces_a = {100000};
  EXPECT_THROW(hausdorff(a, b, bad), InvalidInput);
}

// The hierarchy against brute force: random points near and far from a bumpy sphere, one by one
// and in batches (the Hausdorff path), with good, bad and no hints.
TEST(TriangleBvh, ClosestPointsMatchBruteForce) {
  TriMesh m = generate_sphere(5);
  for (int v = 0; v < m.n_vertices(); ++v) m.V.row(v) *= 1 + 0.1 * std::sin(7 * m.V(v, 0)) * std::cos(5 * m.V(v, 1));
  const TriangleBvh bvh(m);
  ASSERT_EQ(bvh.n_triangles(), m.n_faces());
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 600; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    pts.push_back(d.normalized() * (i % 3 == 0 ? 1.0 + 0.002 * g(rng) : std::abs(1 + 0.7 * g(rng))));
  }
  auto brute = [&](const Eigen::Vector3d& p) {
    double best = 1e300;
    for (int f = 0; f < m.n_faces(); ++f)
      best = std::min(best, (closest_point_on_triangle(p, m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2))) - p).squaredNorm());
    return best;
  };
  std::vector<double> batch(pts.size());
  int hint = 17;
  for (size_t i = 0; i < pts.size(); i += 8) bvh.squared_distances(&pts[i], static_cast<int>(std::min<size_t>(8, pts.size() - i)), &batch[i], hint);
  for (size_t i = 0; i < pts.size(); ++i) {
    const double b = brute(pts[i]);
    EXPECT_NEAR(bvh.closest(pts[i]).squared_distance, b, 1e-15 * (1 + b)) << i;
    EXPECT_NEAR(bvh.closest(pts[i], static_cast<int>(i * 31) % m.n_faces()).squared_distance, b, 1e-15 * (1 + b)) << i;
    EXPECT_NEAR(batch[i], b, 1e-15 * (1 + b)) << i;
  }
  TriMesh flat;
  flat.V = Eigen::MatrixX3d::Zero(3, 3);
  flat.F.resize(1, 3);
  flat.F << 0, 1, 2;
  EXPECT_THROW(TriangleBvh{flat}, InvalidInput);
}

TEST(Thesis, FandiskRemeshErrorAndAssistedCreases) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  const Connectivity conn(in.mesh.F, in.mesh.n_vertices());
  const CutResult cut = cut_to_disk(in.mesh, conn);
  RegionSets s;
  s.adjust = faces_at_sharp_edges(in.mesh, conn, 30);
  HausdorffOptions on_creases;
  on_creases.faces_a = s.adjust;
  for (int n : {23, 32, 45, 64}) {
    const ParamResult p = parameterize(in.mesh, {.grid = n}, &cut);
    const std::vector<Region> base = region_labels(s, in.mesh.n_faces());
    std::vector<Region> labels(p.mesh.n_faces());
    for (int f = 0; f < p.mesh.n_faces(); ++f) labels[f] = base[p.face_parent[f]];
    const AssistResult a = assist(p, labels, in.mesh.n_vertices());
    const RemeshResult r0 = remesh_geometry_image(p.mesh, p.uv, n), r1 = remesh_geometry_image(p.mesh, a.uv, n);
    const double crease_init = hausdorff(in.mesh, r0.stitched, on_creases).a_to_b.mean;
    const double crease_user = hausdorff(in.mesh, r1.stitched, on_creases).a_to_b.mean;
    EXPECT_LT(crease_user, crease_init) << "n = " << n;  // the thesis's claim
    if (n == 64) {
      EXPECT_LE(hausdorff(in.mesh, r0.stitched).mean, 0.021);  // Table 4.5; measured 0.0025
    }
  }
}

TEST(RunCli, DemoWritesTheReport) {
  const std::string dir = test::temp_dir("demo");
  std::string out;
  ASSERT_EQ(test::run(test::cli_path() + " demo --grids 9,17 --out " + dir + "/d --json 2>/dev/null", &out), 0);
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["input"]["vertices"], 5402);
  EXPECT_EQ(j["remeshes"].size(), 6u);  // 2 grids x (initial, descent, spring)
  for (const auto& r : j["remeshes"]) {
    EXPECT_TRUE(r["manifold"].get<bool>());
    EXPECT_EQ(r["genus"], 0);
  }
  EXPECT_TRUE(std::filesystem::exists(dir + "/d/report.html"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/d/checker_descent.png"));
  EXPECT_GT(j["maps"]["descent"]["adjust"]["density_after"].get<double>(), 2 * j["maps"]["descent"]["adjust"]["density_before"].get<double>());
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

// Issue 20: `param`'s output read back is always accepted as the init map of the same input,
// vertex insertion included, with the same face parents (so painted labels land on the same faces).
class SharedInitMap : public ::testing::TestWithParam<const char*> {};

TEST_P(SharedInitMap, ParamOutputIsAcceptedBackWithItsFaceParents) {
  UVBRUSH_LOAD_SHARED(in, GetParam());
  Project a(in.mesh);
  const auto p = a.map();
  const io::LoadedMesh back = io::parse_obj(io::obj_text(p->mesh, &p->uv), "param output");
  ASSERT_TRUE(back.uv.has_value());
  Project b(in.mesh);
  const auto q = b.adopt_map(back.mesh, *back.uv);
  int wrong = 0;
  for (size_t f = 0; f < p->face_parent.size(); ++f)
    if (q->face_parent[f] != p->face_parent[f] && wrong++ < 3)
      ADD_FAILURE() << GetParam() << ": face " << f << " (" << p->mesh.F.row(static_cast<Eigen::Index>(f)) << ") parent "
                    << q->face_parent[f] << " (" << in.mesh.F.row(q->face_parent[f]) << "), expected " << p->face_parent[f]
                    << " (" << in.mesh.F.row(p->face_parent[f]) << "); " << p->mesh.n_faces() << " faces, "
                    << in.mesh.n_vertices() << " input vertices";
  EXPECT_EQ(wrong, 0) << p->inserted_vertices << " inserted vertices";
  EXPECT_EQ(q->inserted_vertices, p->inserted_vertices);
  EXPECT_TRUE(q->uv.uv == p->uv.uv);
}

INSTANTIATE_TEST_SUITE_P(Meshes, SharedInitMap,
                         ::testing::Values("bunny.off", "3holes.off", "beetle.off", "cow.off", "fertility.off", "halftunnel.off",
                                           "rocker-arm.obj", "cheburashka.off", "fandisk.obj", "camelhead.off", "face.obj",
                                           "decimated-knight.off", "bumpy-cube.obj", "lilium.obj", "sphere.obj", "cube.obj"),
                         [](const auto& info) {
                           std::string s = info.param;
                           s = s.substr(0, s.find_first_of('.'));
                           for (char& c : s) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return s;
                         });


TEST(FuzzRegressions, RequantizeRefusesASelfMatedCutPath) {
  // fuzz_uv_obj: a chart whose cut-path mates itself read paths[-1] (UBSan).
  const std::string obj = R"OBJ(# uvbrush
v -1 -1 -1
v -1 -1 0
v -1 0 0
v -1 0 -1
v -1 1 7
v -1 1 -1
v -1 -1 1
v -1 0 1
v -1 1 1
v 1 -1 -1
v 1 0 -1
v 1 0 0
v 1 -1 0
v 1 0 1
v 1 -1 1
v 1 1 -1
v 1 1 0
v 1 1 1
v 0 -1 -1
v 0 -1 0
v 0 -1 1
v 0 1 0
v 0 1 -1
v 0 1 1
v 0 0 -1
v 0 0 1
vt 0.5 1
vt 1 1
vt 1 0
vt 0.7928932188134524 0
vt 0.29289321881345254 1
vt 0.25796334367139573 0.8715481346346765
vt 0.75 1
vt 0.22831561546153295 0.67634146273417
vt 0.4511128321784151 0.7377995813719831
vt 0.5790406768063261 0.058502030840777236
vt 0.5 0
vt 0 1
vt 0.07337990122215464 0.6820290130228833
vt 1 0.5
vt 0.7770138562064114 0.5682270549488064
vt 0.5671003222162339 0.40557744078198177
vt 0.7792991030335082 0.3475992609391619
vt 0.31850481181529583 0.26337574521498996
vt 0.5776355753180713 0.2561705309041808
vt 0.5734989452529561 0.5652154329098485
vt 0.3189754973957154 0.4227295042801836
vt 0 0.25
vt 1 0.75
vt 1 0.25
vt 0.8324510787069839 0.19168978006856557
vt 0.5588785869653626 0.1565656212060378
vt 0.22676235242456033 0.5365686189408082
vt 0.5273219678442053 0.6525986015084106
vt 0 0
vt 0 0.5
vt 0.8228991066433963 0.7503705138958575
vt 0.24383874605655576 0.10694898539688827
f 1/1 2/5 3/6
f 1/1 3/6 4/7
f 4/7 3/6 5/8
f 4/7 5/8 6/9
f 2/4 7/10 8/11
f 2/5 8/12 3/6
f 3/6 8/12 9/13
f 3/6 9/13 5/8
f 10/14 11/15 12/16
f 10/14 12/16 13/17
f 13/17 12/16 14/18
f 13/17 14/18 15/19
f 11/15 16/20 17/21
f 11/15 17/21 12/16
f 12/16 17/21 18/22
f 12/16 18/22 14/18
f 1/3 19/24 20/25
f 1/3 20/25 2/4
f 2/4 20/25 21/26
f 2/4 21/26 7/10
f 19/24 10/14 13/17
f 19/24 13/17 20/25
f 20/25 13/17 15/19
f 20/25 15/19 21/26
f 6/9 5/8 22/27
f 6/9 22/27 23/28
f 23/28 22/27 17/21
f 23/28 17/21 16/20
f 5/8 9/13 24/30
f 5/8 24/30 22/27
f 22/27 24/30 18/22
f 22/27 18/22 17/21
f 1/2 4/7 25/31
f 1/2 25/31 19/23
f 19/23 25/31 11/15
f 19/23 11/15 10/14
f 4/7 6/9 23/28
f 4/7 23/28 25/31
f 25/31 23/28 16/20
f 25/31 16/20 11/15
f 7/10 21/26 26/32
f 7/10 26/32 8/11
f 8/11 26/32 24/29
f 8/12 24/30 9/13
f 21/26 15/19 14/18
f 21/26 14/18 26/32
f 26/32 14/18 18/22
f 26/32 10/22 24/29
)OBJ";
  const io::LoadedMesh m = io::parse_obj(obj);
  ASSERT_TRUE(m.uv);
  EXPECT_THAT([&] { requantize_square_map(m.mesh, *m.uv, 7); },
              testing::ThrowsMessage<InvalidInput>(testing::HasSubstr("its own mate")));
}

}  // namespace
}  // namespace uvbrush
