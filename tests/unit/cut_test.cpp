#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include "cut/cut_internal.h"
#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline.h"

namespace uvbrush {
namespace {

// Rebuilds the chart from the exported OBJ (faces over vt indices) and checks it is one disk on
// the unit square: chi = 1, one loop, no flips, UVs in [0,1]^2, boundary UVs on the perimeter;
// for a cut mesh also the geometry-image constraints: every seam edge has the same UV length on
// both sides, and cut-nodes (vertices with seam degree != 2) sit on grid points of G intervals.
void expect_square_chart(const TriMesh& mesh, const ParamResult& r, const std::string& tag) {
  const std::string dir = test::temp_dir("cut");
  io::write_obj(dir + "/m.obj", r.mesh, &r.uv);
  const io::LoadedMesh back = io::load_mesh(dir + "/m.obj");
  ASSERT_TRUE(back.uv.has_value()) << tag;
  EXPECT_EQ(back.mesh.n_vertices(), mesh.n_vertices() + r.inserted_vertices) << tag;
  EXPECT_TRUE(back.mesh.V.topRows(mesh.n_vertices()) == mesh.V) << tag << ": input vertex list changed";
  const Connectivity chart(back.uv->F_uv, static_cast<int>(back.uv->uv.rows()));
  EXPECT_EQ(chart.n_components(), 1) << tag;
  EXPECT_EQ(chart.n_boundary_loops(), 1) << tag;
  EXPECT_EQ(chart.euler_characteristic(), 1) << tag;
  const UvMetrics m = uv_metrics(back.mesh, *back.uv);
  EXPECT_EQ(m.flipped, 0) << tag;
  EXPECT_EQ(m.degenerate_uv, 0) << tag;
  const Eigen::MatrixX2d& uv = back.uv->uv;
  EXPECT_GE(uv.minCoeff(), 0.0) << tag;
  EXPECT_LE(uv.maxCoeff(), 1.0) << tag;
  for (int v : chart.boundary_loops()[0]) {
    const double u = uv(v, 0), w = uv(v, 1);
    EXPECT_LE(std::min({u, 1 - u, w, 1 - w}), 1e-12) << tag << " boundary UV off the perimeter";
  }
  if (!r.was_cut) return;
  // Boundary edges of the chart, keyed by their 3D edge.
  std::map<std::pair<int, int>, std::vector<double>> seam;
  std::vector<int> vertex_of_uv(uv.rows(), -1);
  for (int f = 0; f < back.mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) vertex_of_uv[back.uv->F_uv(f, k)] = back.mesh.F(f, k);
  for (int h = 0; h < chart.n_halfedges(); ++h) {
    if (!chart.is_boundary_halfedge(h)) continue;
    const int a = chart.from(h), b = chart.to(h);
    const int va = vertex_of_uv[a], vb = vertex_of_uv[b];
    seam[{std::min(va, vb), std::max(va, vb)}].push_back((uv.row(a) - uv.row(b)).norm());
  }
  std::map<int, int> seam_degree;
  double worst = 0;
  for (const auto& [edge, lengths] : seam) {
    ++seam_degree[edge.first], ++seam_degree[edge.second];
    ASSERT_LE(lengths.size(), 2u);
    if (lengths.size() == 2) worst = std::max(worst, std::abs(lengths[0] - lengths[1]) / lengths[0]);
  }
  EXPECT_LE(worst, 1e-10) << tag << ": mate seam edges differ in UV length";
  const double G = r.grid_intervals;
  ASSERT_GT(G, 0);
  int nodes = 0;
  for (int v : chart.boundary_loops()[0]) {
    if (seam_degree[vertex_of_uv[v]] == 2) continue;
    ++nodes;
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(G * uv(v, c), std::round(G * uv(v, c)), 1e-9) << tag << " node off the grid";
  }
  EXPECT_GE(nodes, 1) << tag;
}

TEST(Cut, GeneratedCubeBecomesOneSquareChart) {
  const TriMesh cube = generate_cube(12);
  const ParamResult r = parameterize(cube);
  EXPECT_TRUE(r.was_cut);
  EXPECT_GT(r.cut.cut_edges, 1);
  expect_square_chart(cube, r, "cube");
  // Augmentation only ever lowers the circle stretch.
  for (size_t i = 1; i < r.cut.augment_l2.size(); ++i) EXPECT_LT(r.cut.augment_l2[i], r.cut.augment_l2[i - 1]);
}

TEST(Cut, TorusGenusOne) {
  const TriMesh torus = generate_torus(30);
  const ParamResult r = parameterize(torus, {.domain = Domain::Circle});
  EXPECT_TRUE(r.was_cut);
  EXPECT_EQ(r.metrics.flipped, 0);
  EXPECT_EQ(r.metrics.degenerate_uv, 0);
}

class SharedCut : public ::testing::TestWithParam<const char*> {};

TEST_P(SharedCut, OneFlipFreeSquareChartWithMatchingSeams) {
  UVBRUSH_LOAD_SHARED(in, GetParam());
  const ParamResult r = parameterize(in.mesh);
  if (r.was_cut && in.mesh.n_faces() > 1000) {  // the 12-face cube.obj needs a large share
    EXPECT_GT(r.cut.cut_percent, 0.0);
    EXPECT_LT(r.cut.cut_percent, 5.0);
  }
  expect_square_chart(in.mesh, r, GetParam());
}

// Every valid mesh of ../shared/meshes but the large armadillo: genus 0, 1, 3, 4; 1, 3, 11 loops.
INSTANTIATE_TEST_SUITE_P(Meshes, SharedCut,
                         ::testing::Values("cube.obj", "sphere.obj", "decimated-knight.off", "bunny.off", "cow.off",
                                           "fandisk.obj", "cheburashka.off", "bumpy-cube.obj", "rocker-arm.obj",
                                           "3holes.off", "fertility.off", "halftunnel.off", "beetle.off",
                                           "camelhead.off", "face.obj", "lilium.obj"),
                         [](const auto& info) {
                           std::string s = info.param;
                           for (char& ch : s) if (!isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });

TEST(Cut, BunnyBeatsTheThesisStretch) {
  UVBRUSH_LOAD_SHARED(in, "bunny.off");
  EXPECT_LE(parameterize(in.mesh).metrics.l2_stretch, 1.291);  // seed thesis Table 4.2; measured 1.248
}

TEST(Cut, DeterministicAndNoInsertWithoutPermission) {
  UVBRUSH_LOAD_SHARED(in, "halftunnel.off");
  const ParamResult a = parameterize(in.mesh), b = parameterize(in.mesh);
  EXPECT_TRUE(a.uv.uv == b.uv.uv);
  EXPECT_GT(a.inserted_vertices, 0);
  EXPECT_THROW(parameterize(in.mesh, {.allow_insertion = false}), InvalidInput);
}

TEST(Cut, FandiskBeatsTheThesisStretch) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  const ParamResult r = parameterize(in.mesh);
  EXPECT_LE(r.metrics.l2_stretch, 1.257);  // seed thesis Table 4.2; measured 1.194
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TEST(ShortestLoops, AGenusSevenSlabGetsAFlipFreeSquareMapWithHalfThePeelingsStretch) {
  // The untightened peeling's cut of this polycube slab leaves long pockets whose first corner
  // placement folds (another phase maps it, L2 7.64); the shortest loops give 3.97, the tightened
  // peeling 2.54 (measured).
  const TriMesh slab = generate_holes(7, 7);
  ParamOptions peel;
  peel.cut.initial = InitialCut::Peel;
  peel.cut.tighten_steps = 0;
  const ParamResult p = parameterize(slab, peel);
  EXPECT_EQ(p.metrics.flipped, 0);
  const ParamResult r = parameterize(slab);
  EXPECT_EQ(r.metrics.flipped, 0);
  EXPECT_LT(r.metrics.l2_stretch, 3.0);
  EXPECT_LT(r.metrics.l2_stretch, 0.5 * p.metrics.l2_stretch);
  EXPECT_GT(r.cut.tightened_paths, 0);
  EXPECT_LT(r.cut.cut_percent, 0.6 * p.cut.cut_percent);  // measured 1.63 % vs 3.18 %
  const Connectivity conn(slab.F, slab.n_vertices());
  EXPECT_EQ(conn.genus(), 7);
}

TEST(ShortestLoops, FoldingCornerPhasesAreRetried) {
  // Cut by both methods, the first corner phase of these slabs folds at n = 64; other phases map them.
  for (const auto& [g, n] : std::vector<std::pair<int, int>>{{5, 9}, {5, 12}, {7, 12}}) {
    ParamOptions o;
    o.grid = 64;
    const ParamResult r = parameterize(generate_holes(g, n), o);
    EXPECT_EQ(r.metrics.flipped, 0) << g << " " << n;
  }
}

TEST(ShortestLoops, AutoKeepsTheCutWhoseMapStretchesLess) {
  // Auto maps the peeling's and the loops' cuts on the square (tightened, and untightened too up to
  // 200k faces) and keeps the lower L2: never above either method alone, and below the maps of
  // the cuts before tightening (3holes 1.724, fertility 1.804).
  ParamOptions peel, loops, old;
  peel.cut.initial = InitialCut::Peel;
  loops.cut.initial = InitialCut::Loops;
  old.cut.tighten_steps = 0;
  old.cut.homology_bases = 0;
  for (const char* name : {"3holes.off", "fertility.off"}) {
    UVBRUSH_LOAD_SHARED(in, name);
    const ParamResult p = parameterize(in.mesh, peel), l = parameterize(in.mesh, loops), a = parameterize(in.mesh),
                      o = parameterize(in.mesh, old);
    EXPECT_LE(a.metrics.l2_stretch, p.metrics.l2_stretch + 1e-12) << name;
    EXPECT_LE(a.metrics.l2_stretch, l.metrics.l2_stretch + 1e-12) << name;
    EXPECT_LT(a.metrics.l2_stretch, 0.97 * o.metrics.l2_stretch) << name;  // measured 1.308 vs 1.724, 1.679 vs 1.804
    EXPECT_EQ(a.metrics.flipped, 0) << name;
  }
}

// Tightening moves each cut-path onto the shortest path across the annulus it leaves: the cut of
// every shared mesh with handles gets shorter and stays one disk.
TEST(ShortestLoops, TighteningShortensTheCut) {
  for (const char* name : {"3holes.off", "fertility.off", "halftunnel.off"}) {
    UVBRUSH_LOAD_SHARED(in, name);
    const Connectivity conn(in.mesh.F, in.mesh.n_vertices());
    CutOptions o;
    o.augment = 0;
    const CutResult t = cut_to_disk(in.mesh, conn, o);
    o.tighten_steps = 0;
    const CutResult u = cut_to_disk(in.mesh, conn, o);
    o.homology_bases = 0;
    const CutResult before = cut_to_disk(in.mesh, conn, o);  // the cut before this round
    EXPECT_GT(t.tightened_paths, 0) << name;
    EXPECT_LT(t.cut_percent, u.cut_percent) << name;  // measured 3holes 1.38 vs 1.50 %, fertility 1.40 vs 1.76 %
    EXPECT_LT(t.cut_percent, 0.75 * before.cut_percent) << name;  // measured 1.38 vs 2.06 %, 1.40 vs 2.12 %, 0.64 vs 1.06 %
    EXPECT_LT(t.cut_percent, 1.45) << name;
    for (int e = 0; e < conn.n_edges(); ++e)  // input boundaries stay on the cut (halftunnel: 3 loops)
      if (conn.is_boundary_edge(e)) {
        EXPECT_TRUE(t.is_cut[e]) << name << " edge " << e;
      }
  }
}

// The cow midpoint-subdivided once (22k faces): the circle map of its two-edge seed cut is
// squeezed past double precision (5 degenerate triangles; the whole map failed before). The
// augmentation then grows the cut toward the farthest vertex until a map is usable, and goes on
// as usual: a flip-free square chart.
TEST(Cut, AnUnusableFirstCircleMapGrowsTheCutTowardTheFarthestVertex) {
  UVBRUSH_LOAD_SHARED(in, "cow.off");
  const TriMesh cow = midpoint_subdivide(in.mesh);
  const ParamResult r = parameterize(cow);
  ASSERT_FALSE(r.cut.augment_l2.empty());
  EXPECT_FALSE(std::isfinite(r.cut.augment_l2.front()));
  EXPECT_GE(r.cut.augment_iterations, 2);
  for (size_t i = 2; i < r.cut.augment_l2.size(); ++i) EXPECT_LT(r.cut.augment_l2[i], r.cut.augment_l2[i - 1]);
  EXPECT_LT(r.metrics.l2_stretch, 1.45);  // measured 1.356 (the 5.5k-face cow: 1.424)
  expect_square_chart(cow, r, "cow x4");
}

// The coarse copy the hierarchical augmentation decides on keeps the topology (components, genus,
// boundary loops and every boundary vertex), names input vertices at their own positions, keeps
// every triangle's orientation consistent (Connectivity would throw otherwise) and hits its size.
TEST(CoarseCopy, KeepsTheTopologyAndNamesInputVertices) {
  TriMesh open_holes = generate_holes(2, 8);
  // Two boundary loops: drop two faces far apart.
  open_holes.F.row(0) = open_holes.F.row(open_holes.n_faces() - 1);
  open_holes.F.row(open_holes.n_faces() / 2) = open_holes.F.row(open_holes.n_faces() - 2);
  open_holes.F.conservativeResize(open_holes.n_faces() - 2, 3);
  for (const auto& [name, mesh] : std::vector<std::pair<std::string, TriMesh>>{
           {"torus", generate_torus(80)}, {"sphere", generate_sphere(40)}, {"holes with 2 loops", open_holes}}) {
    const Connectivity fine(mesh.F, mesh.n_vertices());
    const int target = mesh.n_faces() / 3;
    const detail::CoarseCopy cc = detail::coarse_copy(mesh, target);
    const Connectivity coarse(cc.mesh.F, cc.mesh.n_vertices());
    EXPECT_LE(cc.mesh.n_faces(), target) << name;
    EXPECT_GE(cc.mesh.n_faces(), target - 2) << name;
    EXPECT_EQ(coarse.n_components(), 1) << name;
    EXPECT_EQ(coarse.genus(), fine.genus()) << name;
    EXPECT_EQ(coarse.n_boundary_loops(), fine.n_boundary_loops()) << name;
    ASSERT_EQ(static_cast<int>(cc.fine_vertex.size()), cc.mesh.n_vertices()) << name;
    std::vector<char> seen(static_cast<size_t>(mesh.n_vertices()), 0);
    int boundary = 0, fine_boundary = 0;
    for (int v = 0; v < cc.mesh.n_vertices(); ++v) {
      const int w = cc.fine_vertex[static_cast<size_t>(v)];
      ASSERT_TRUE(w >= 0 && w < mesh.n_vertices() && !seen[static_cast<size_t>(w)]) << name;
      seen[static_cast<size_t>(w)] = 1;
      EXPECT_TRUE(cc.mesh.V.row(v) == mesh.V.row(w)) << name;
      boundary += coarse.is_boundary_vertex(v);
    }
    for (int v = 0; v < mesh.n_vertices(); ++v) fine_boundary += fine.is_boundary_vertex(v);
    EXPECT_EQ(boundary, fine_boundary) << name;
  }
}

// Hierarchical augmentation (CutOptions::coarse_above, opt-in): the armadillo's augmentation
// planned on a 40k-face copy gives a square chart with matching seams, every planned path on the
// cut, and an L2 within 10 % of the full-size trials' (measured +5.0 % here; from -2.3 % to
// +9.6 % on six meshes of 0.32-1.38M faces with 100k-face copies: README "Performance at scale").
TEST(Cut, HierarchicalAugmentationMatchesTheFullSizeTrials) {
  UVBRUSH_LOAD_SHARED(in, "armadillo.obj");
  ParamOptions full;  // coarse_above = -1, the default
  ParamOptions coarse;
  coarse.cut.coarse_above = 0;
  coarse.cut.coarse_faces = 40000;
  const ParamResult a = parameterize(in.mesh, full), b = parameterize(in.mesh, coarse);
  EXPECT_EQ(a.cut.augment_coarse_faces, 0);
  EXPECT_GT(b.cut.augment_coarse_faces, 30000);
  EXPECT_LE(b.cut.augment_coarse_faces, 40000);
  EXPECT_GE(b.cut.augment_iterations, 3);
  EXPECT_EQ(b.cut.augment_starts.size(), static_cast<size_t>(b.cut.augment_iterations));
  EXPECT_LE(b.metrics.l2_stretch, 1.10 * a.metrics.l2_stretch);
  expect_square_chart(in.mesh, b, "armadillo, hierarchical");
}

}  // namespace
}  // namespace uvbrush
