#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/assist/regions.h"
#include "uvbrush/assist/reparam.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/param/stretch.h"
#include "uvbrush/pipeline.h"

namespace uvbrush {
namespace {

using ::testing::HasSubstr;

std::vector<Region> labels_for(const ParamResult& p, const RegionSets& sets, int n_input_faces) {
  const std::vector<Region> base = region_labels(sets, n_input_faces);
  std::vector<Region> out(p.mesh.n_faces());
  for (int f = 0; f < p.mesh.n_faces(); ++f) out[f] = base[p.face_parent[f]];
  return out;
}

void expect_valid_square_map(const ParamResult& p, const AssistResult& r) {
  EXPECT_EQ(r.metrics.flipped, 0);
  EXPECT_EQ(r.metrics.degenerate_uv, 0);
  EXPECT_EQ(count_invalid_faces(p.disk.mesh, r.uv.uv), 0);
  // The boundary (with its geometry-image constraints) is untouched, bit for bit.
  for (int w : p.disk.loop) EXPECT_TRUE(r.uv.uv.row(w) == p.disk_uv.row(w));
}

TEST(Regions, WeightsFollowEquation34) {
  const TriMesh g = generate_grid(6);
  const Connectivity conn(g.F, g.n_vertices());
  RegionSets s;
  s.adjust = {0, 1, 2};
  const std::vector<Region> labels = region_labels(s, g.n_faces());
  const Eigen::VectorXd w = face_weights(g, conn, labels);
  RegionSets inner;
  inner.adjust = {28, 29};  // a cell away from the boundary: flat, K = 0 at its corners
  const std::vector<Region> li = region_labels(inner, g.n_faces());
  const Eigen::VectorXd wi = face_weights(g, conn, li);
  EXPECT_NEAR(wi(28), std::log(49.0), 1e-12);
  EXPECT_NEAR(face_weights(g, conn, li, 2.0)(29), 2 * std::log(49.0), 1e-12);
  EXPECT_EQ(wi(10), 1.0);
  // The corner face touches a boundary corner with angle defect pi - pi/2 > 1: larger weight.
  EXPECT_GT(w(0), std::log(49.0));
  for (int f = 0; f < g.n_faces(); ++f) EXPECT_GE(w(f), 1.0);
  RegionSets bad;
  bad.adjust = {g.n_faces()};
  EXPECT_THROW(region_labels(bad, g.n_faces()), InvalidInput);
  int both = 0;
  RegionSets twice{{3, 4}, {4}};
  const auto l2 = region_labels(twice, g.n_faces(), &both);
  EXPECT_EQ(both, 1);
  EXPECT_EQ(l2[4], Region::Fixed);
}

TEST(Regions, SelectionJsonErrors) {
  EXPECT_EQ(io::parse_selection_json(R"({"adjust":[3,1,3],"fixed":[]})").adjust, (std::vector<int>{1, 3}));
  EXPECT_THROW(io::parse_selection_json("{\"adjust\": [1,"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"adjust": ["a"]})"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"adjust": [1.5]})"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"paint": [1]})"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"([1, 2])"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"adjust": [-1]})"), InvalidInput);
}

TEST(Regions, KnightLabelsBecomeFaceSets) {
  UVBRUSH_LOAD_SHARED(in, "decimated-knight.off");
  const std::string p = test::shared_mesh_path("decimated-knight-selection.dmat");
  const std::vector<int> labels = io::read_vertex_labels(p, in.mesh.n_vertices());
  const RegionSets s = io::sets_from_vertex_labels(in.mesh, labels, {0, 1}, {2});
  EXPECT_GT(s.adjust.size(), 0u);
  EXPECT_GT(s.fixed.size(), 0u);
  EXPECT_THROW(io::read_vertex_labels(p, 10), InvalidInput);
}

TEST(Assist, EmptyRegionsChangeNothingBad) {
  UVBRUSH_LOAD_SHARED(in, "lilium.obj");
  const ParamResult p = parameterize(in.mesh);
  const std::vector<Region> none(p.mesh.n_faces(), Region::None);
  const AssistResult spring = assist(p, none, in.mesh.n_vertices(), {.solver = AssistSolver::Spring});
  EXPECT_TRUE(spring.uv.uv == p.uv.uv);  // empty R_a: the initial map, unchanged
  const AssistResult descent = assist(p, none, in.mesh.n_vertices(), {.descent = {.max_sweeps = 3}});
  EXPECT_LE(descent.metrics.l2_stretch, p.metrics.l2_stretch + 1e-12);  // plain L2 not increased
  expect_valid_square_map(p, descent);
}

class CreaseAssist : public ::testing::TestWithParam<AssistSolver> {};

TEST_P(CreaseAssist, FandiskCreasesGetTwiceTheDensity) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  const ParamResult p = parameterize(in.mesh);
  const Connectivity conn(in.mesh.F, in.mesh.n_vertices());
  RegionSets s;
  s.adjust = faces_at_sharp_edges(in.mesh, conn, 30);
  const AssistResult r = assist(p, labels_for(p, s, in.mesh.n_faces()), in.mesh.n_vertices(), {.solver = GetParam()});
  expect_valid_square_map(p, r);
  EXPECT_GE(r.adjust.density_after, 2 * r.adjust.density_before);
  // Descent minimises Ew inside a fixed boundary, so Lw(M) drops; the spring step is a heuristic
  // re-weighting whose first step is always taken (ALGORITHMS.md decision 7) and may raise it.
  if (GetParam() == AssistSolver::Descent) {
    EXPECT_LT(r.weighted_after, r.weighted_before);
  }
  EXPECT_GT(r.metrics.l2_stretch, p.metrics.l2_stretch);  // the global price (thesis: 1.257 -> 2.468)
}

TEST_P(CreaseAssist, GeneratedCubeEdgesGetTwiceTheDensity) {
  const TriMesh cube = generate_cube(30);
  const ParamResult p = parameterize(cube);
  const Connectivity conn(cube.F, cube.n_vertices());
  RegionSets s;
  s.adjust = faces_at_sharp_edges(cube, conn, 30);
  EXPECT_GT(s.adjust.size(), 700u);
  const AssistResult r = assist(p, labels_for(p, s, cube.n_faces()), cube.n_vertices(), {.solver = GetParam()});
  expect_valid_square_map(p, r);
  EXPECT_GE(r.adjust.density_after, 2 * r.adjust.density_before);
}

INSTANTIATE_TEST_SUITE_P(Solvers, CreaseAssist, ::testing::Values(AssistSolver::Descent, AssistSolver::Spring),
                         [](const auto& info) { return info.param == AssistSolver::Descent ? "descent" : "spring"; });

TEST(Assist, FixedRegionIsBitIdenticalAndRunsAreDeterministic) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  const ParamResult p = parameterize(in.mesh);
  const Connectivity conn(in.mesh.F, in.mesh.n_vertices());
  RegionSets s;
  s.adjust = faces_at_sharp_edges(in.mesh, conn, 30);
  s.fixed = faces_in_sphere(in.mesh, Eigen::Vector3d(2.6, 15, -0.9), 1.5);
  ASSERT_GT(s.fixed.size(), 1000u);
  const std::vector<Region> labels = labels_for(p, s, in.mesh.n_faces());
  const AssistOptions o{.descent = {.max_sweeps = 5, .seed = 7}};
  const AssistResult a = assist(p, labels, in.mesh.n_vertices(), o);
  const AssistResult b = assist(p, labels, in.mesh.n_vertices(), o);
  EXPECT_TRUE(a.uv.uv == b.uv.uv);
  EXPECT_EQ(a.fixed.max_uv_change, 0.0);
  for (int f = 0; f < p.mesh.n_faces(); ++f)
    if (labels[f] == Region::Fixed) {
      for (int k = 0; k < 3; ++k) ASSERT_TRUE(a.uv.uv.row(p.uv.F_uv(f, k)) == p.uv.uv.row(p.uv.F_uv(f, k)));
    }
  expect_valid_square_map(p, a);
  EXPECT_GT(a.adjust.density_after, a.adjust.density_before);
  // Through the CLI files: written UVs of fixed faces are the same decimal strings as the init map's.
}

TEST(Assist, InitMapFromFileReproducesTheSpringWeights) {
  UVBRUSH_LOAD_SHARED(in, "lilium.obj");
  const ParamResult p = parameterize(in.mesh);
  std::string warning;
  const ParamResult q = chart_from_uv(p.mesh, p.uv, &warning);
  EXPECT_TRUE(warning.empty()) << warning;
  EXPECT_LT((q.weights - p.weights).cwiseAbs().maxCoeff() / p.weights.cwiseAbs().maxCoeff(), 1e-9);
}

TEST(AssistCli, BadSelectionsFailWithoutOutput) {
  const std::string dir = test::temp_dir("assist");
  const std::string cli = test::cli_path();
  ASSERT_EQ(test::run(cli + " generate grid --n 8 -o " + dir + "/g.obj 2>/dev/null"), 0);
  std::ofstream(dir + "/range.json") << R"({"adjust": [100000]})";
  std::ofstream(dir + "/broken.json") << R"({"adjust": [1, 2)";
  std::string err;
  EXPECT_EQ(test::run(cli + " assist " + dir + "/g.obj -o " + dir + "/o.obj --selection " + dir + "/range.json 2>&1", &err), 3);
  EXPECT_THAT(err, HasSubstr("out of range"));
  EXPECT_EQ(test::run(cli + " assist " + dir + "/g.obj -o " + dir + "/o.obj --selection " + dir + "/broken.json 2>&1", &err), 4);
  EXPECT_THAT(err, HasSubstr("malformed JSON"));
  EXPECT_EQ(test::run(cli + " assist " + dir + "/g.obj -o " + dir + "/o.obj 2>&1", &err), 3);
  EXPECT_THAT(err, HasSubstr("selection is empty"));
  EXPECT_EQ(test::run(cli + " assist " + dir + "/g.obj -o " + dir + "/o.obj --adjust-sphere 1,2 2>&1", &err), 2);  // a bad option value
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.obj"));
  std::string out;
  ASSERT_EQ(test::run(cli + " assist " + dir + "/g.obj -o " + dir + "/o.obj --adjust-sphere 0.5,0.5,0,0.2 --json", &out), 0);
  const auto j = nlohmann::json::parse(out);
  for (const char* k : {"L2_stretch", "flipped", "adjust", "fixed", "max_fixed_uv_change"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_GT(j["adjust"]["density_after"].get<double>(), j["adjust"]["density_before"].get<double>());
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

// A ratio search's spring solves take the first solve's round count: stopped by the tolerance
// (or a rise), the count jumped with the strength and so did the ratio (armadillo's head ball:
// 1.79 at strength 0.55, 2.34 at 0.6, so R = 2 was not met). run(w, k) takes exactly k rounds.
TEST(Assist, SpringRunTakesExactlyTheRoundsAsked) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  const ParamResult p = parameterize(in.mesh);
  const Connectivity dconn(p.disk.mesh.F, p.disk.mesh.n_vertices());
  SpringReparameterizer spring(p.disk.mesh, dconn, p.disk.loop, p.weights, p.disk_uv);
  Eigen::VectorXd w = Eigen::VectorXd::Ones(p.mesh.n_faces());
  for (int f : faces_at_sharp_edges(p.mesh, Connectivity(p.mesh.F, p.mesh.n_vertices()), 30)) w(f) = 4;
  const Eigen::MatrixX2d free_run = spring.run(w);
  const int by_tolerance = spring.last_iterations();
  EXPECT_GE(by_tolerance, 1);
  EXPECT_EQ((spring.run(w, by_tolerance) - free_run).cwiseAbs().maxCoeff(), 0.0);  // the same rounds, the same map
  for (int k : {3, 6}) {
    ASSERT_LT(by_tolerance, k);
    const Eigen::MatrixX2d u = spring.run(w, k);
    EXPECT_EQ(spring.last_iterations(), k);  // neither the tolerance nor a slight rise stopped it
    EXPECT_EQ(count_invalid_faces(p.disk.mesh, u), 0) << k;
  }
}

// assist() wiring: where the first solve runs several rounds (the knight's ball: 3), the search's
// returned solve took exactly the rounds of a plain solve at the starting strength.
TEST(Assist, SpringRatioSearchKeepsTheFirstSolvesRounds) {
  UVBRUSH_LOAD_SHARED(in, "decimated-knight.off");
  Project project(in.mesh);
  project.map();
  RegionSets sets;
  sets.adjust = project.sphere_faces({0.587367, 0.735233, 0.400981}, 0.1);
  AssistOptions o;
  o.solver = AssistSolver::Spring;
  const auto plain = project.assist(sets, o);
  ASSERT_GT(plain->iterations, 1);
  o.adjust_ratio = 1.5;
  const auto searched = project.assist(sets, o);
  EXPECT_TRUE(searched->ratio.met) << searched->ratio.achieved;
  EXPECT_GT(searched->ratio.solves, 1);
  EXPECT_EQ(searched->iterations, plain->iterations);
  EXPECT_EQ(searched->metrics.flipped, 0);
}

// Issue 20 (spring with R_f): the spring re-solve and the live preview keep every R_f wedge
// bit-identical (constrained like the boundary), flip-free, with no warning.
TEST(Assist, SpringKeepsTheFixedRegionBitIdentical) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  Project project(in.mesh);
  const auto p = project.map();
  const Connectivity conn(in.mesh.F, in.mesh.n_vertices());
  RegionSets s;
  s.adjust = faces_at_sharp_edges(in.mesh, conn, 30);
  s.fixed = faces_in_sphere(in.mesh, Eigen::Vector3d(2.6, 15, -0.9), 1.5);
  const std::vector<Region> labels = project.map_labels(s);
  for (bool preview : {false, true}) {
    const auto r = preview ? project.preview(s) : project.assist(s, {.solver = AssistSolver::Spring});
    EXPECT_EQ(r->fixed.max_uv_change, 0.0) << preview;
    EXPECT_EQ(r->metrics.flipped, 0) << preview;
    // said, not silent: the overlap of the two regions and any shortened spring step
    for (const std::string& w : r->warnings)
      EXPECT_THAT(w, testing::AnyOf(testing::HasSubstr("shortened"), testing::HasSubstr("in both regions; they are fixed"))) << preview;
    EXPECT_THAT(r->warnings, testing::Contains(testing::HasSubstr("in both regions"))) << preview;
    EXPECT_GT(r->adjust.density_after, 1.4 * r->adjust.density_before) << preview;
    for (int f = 0; f < p->mesh.n_faces(); ++f)
      if (labels[f] == Region::Fixed) {
        for (int k = 0; k < 3; ++k) ASSERT_TRUE(r->uv.uv.row(p->uv.F_uv(f, k)) == p->uv.uv.row(p->uv.F_uv(f, k)));
      }
  }
  // A stroke that drops R_f re-analyses the preview's system: the same map as the spring without R_f.
  const auto free_preview = project.preview({s.adjust, {}});
  EXPECT_GT(free_preview->adjust.density_after, 2.0);
}

// The Newton steps reach a painted region that must push the whole map aside: the knight's labels
// start at density 0.42, where the thesis's 20 vertex sweeps end at ~1.1 (README "The descent").
TEST(Assist, NewtonStepsDoubleTheDensityWhereSweepsStall) {
  UVBRUSH_LOAD_SHARED(in, "decimated-knight.off");
  const std::vector<int> vl = io::read_vertex_labels(test::shared_mesh_path("decimated-knight-selection.dmat"), in.mesh.n_vertices());
  const RegionSets s = io::sets_from_vertex_labels(in.mesh, vl, {0, 1, 2}, {});
  ASSERT_GT(s.adjust.size(), 50u);
  Project project(in.mesh);
  const auto p = project.map();
  std::vector<double> energies;
  AssistOptions o;
  o.descent.on_sweep = [&](int, double E) { energies.push_back(E); };
  const auto newton = project.assist(s, o);
  EXPECT_EQ(newton->global_steps, o.descent.global_steps);
  ASSERT_EQ(energies.size(), static_cast<size_t>(newton->global_steps));
  for (size_t i = 1; i < energies.size(); ++i) EXPECT_LT(energies[i], energies[i - 1]);  // Armijo: Ew falls
  EXPECT_EQ(newton->metrics.flipped, 0);
  EXPECT_EQ(newton->metrics.degenerate_uv, 0);
  EXPECT_GE(newton->adjust.density_after, 2.0);
  AssistOptions sweeps;
  sweeps.descent.global_steps = 0;
  sweeps.descent.max_sweeps = 20;
  const auto old = project.assist(s, sweeps);
  EXPECT_EQ(old->global_steps, 0);
  EXPECT_LT(old->adjust.density_after, 1.5);  // what the thesis's descent alone reaches
  EXPECT_LT(newton->weighted_after, old->weighted_after);  // a lower Ew, not just a denser region
}

// The Newton steps sum in a fixed order: one thread and all threads give the same bits.
TEST(Assist, NewtonStepsDoNotDependOnTheThreadCount) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  const ParamResult p = parameterize(in.mesh);
  const Connectivity conn(in.mesh.F, in.mesh.n_vertices());
  RegionSets s;
  s.adjust = faces_at_sharp_edges(in.mesh, conn, 30);
  const std::vector<Region> labels = labels_for(p, s, in.mesh.n_faces());
  const AssistResult all = assist(p, labels, in.mesh.n_vertices());
  AssistResult one;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = assist(p, labels, in.mesh.n_vertices());
  }
  EXPECT_GT(all.global_steps, 0);
  EXPECT_TRUE(all.uv.uv == one.uv.uv);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TEST(Assist, AllFacesPaintedIsSaidNotSilentlyDensityOne) {
  const TriMesh cube = generate_cube(6);
  Project project(cube);
  project.map();
  RegionSets all;
  for (int f = 0; f < cube.n_faces(); ++f) (f % 7 == 0 ? all.fixed : all.adjust).push_back(f);
  const auto r = project.assist(all, {});
  ASSERT_FALSE(r->warnings.empty());
  EXPECT_THAT(r->warnings.front(), ::testing::HasSubstr("every face is in R_a or R_f"));
  EXPECT_NEAR(r->adjust.density_after, r->adjust.density_before, 1e-9);
  RegionSets most = all;
  most.adjust.pop_back();  // one free face
  for (const std::string& w : project.assist(most, {})->warnings) EXPECT_THAT(w, ::testing::Not(::testing::HasSubstr("every face")));
  // A target with no rest to compare with is reported, not met (it vanished from the report).
  RegionSets every;
  for (int f = 0; f < cube.n_faces(); ++f) every.adjust.push_back(f);
  AssistOptions ratio;
  ratio.adjust_ratio = 2;
  const auto t = project.assist(every, ratio);
  EXPECT_EQ(t->ratio.requested, 2);
  EXPECT_FALSE(t->ratio.met);
  EXPECT_THAT(t->warnings, ::testing::Contains(::testing::HasSubstr("there is no rest to compare with")));
  // Nothing painted, or a descent with nothing to do, is said.
  EXPECT_THAT(project.assist(RegionSets{}, {})->warnings, ::testing::Contains(::testing::HasSubstr("no face is painted")));
  AssistOptions idle;
  idle.descent.global_steps = 0;
  idle.descent.max_sweeps = 0;
  const auto i = project.assist(most, idle);
  EXPECT_THAT(i->warnings, ::testing::Contains(::testing::HasSubstr("no Newton steps and no sweeps")));
  EXPECT_TRUE(i->uv.uv == project.initial()->uv.uv);
  idle.solver = AssistSolver::Spring;  // the descent's settings do not apply: said
  EXPECT_THAT(project.assist(most, idle)->warnings, ::testing::Contains(::testing::HasSubstr("does not use the descent's settings")));
  // A group without a target has missed nothing.
  RegionSets grouped;
  grouped.groups.push_back({"g", std::vector<int>(most.adjust.begin(), most.adjust.begin() + 20), 0});
  const auto g = project.assist(grouped, {});
  ASSERT_FALSE(g->ratio.groups.empty());
  EXPECT_TRUE(g->ratio.groups.front().met);
  EXPECT_TRUE(g->ratio.met);
}

}  // namespace
}  // namespace uvbrush
