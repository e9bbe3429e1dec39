#include <gtest/gtest.h>

#include "test_meshes.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline.h"

namespace uvbrush {
namespace {

// Rebuilds the chart from the exported OBJ (faces over vt indices) and checks it is one disk on
// the unit square: chi = 1, one loop, no flips, UVs in [0,1]^2, boundary UVs on the perimeter.
void expect_square_chart(const TriMesh& mesh, const ParamResult& r, const std::string& tag) {
  const std::string dir = test::temp_dir("cut");
  io::write_obj(dir + "/m.obj", mesh, &r.uv);
  const io::LoadedMesh back = io::load_mesh(dir + "/m.obj");
  ASSERT_TRUE(back.uv.has_value()) << tag;
  const Connectivity chart(back.uv->F_uv, static_cast<int>(back.uv->uv.rows()));
  EXPECT_EQ(chart.n_components(), 1) << tag;
  EXPECT_EQ(chart.n_boundary_loops(), 1) << tag;
  EXPECT_EQ(chart.euler_characteristic(), 1) << tag;
  const UvMetrics m = uv_metrics(back.mesh, *back.uv);
  EXPECT_EQ(m.flipped, 0) << tag;
  EXPECT_EQ(m.degenerate_uv, 0) << tag;
  EXPECT_GE(back.uv->uv.minCoeff(), 0.0) << tag;
  EXPECT_LE(back.uv->uv.maxCoeff(), 1.0) << tag;
  for (int v : chart.boundary_loops()[0]) {
    const double u = back.uv->uv(v, 0), w = back.uv->uv(v, 1);
    EXPECT_LE(std::min({u, 1 - u, w, 1 - w}), 1e-12) << tag << " boundary UV off the perimeter";
  }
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

TEST_P(SharedCut, OneFlipFreeSquareChart) {
  UVBRUSH_LOAD_SHARED(in, GetParam());
  const ParamResult r = parameterize(in.mesh);
  EXPECT_TRUE(r.was_cut);
  EXPECT_GT(r.cut.cut_percent, 0.0);
  EXPECT_LT(r.cut.cut_percent, 2.0);
  expect_square_chart(in.mesh, r, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Meshes, SharedCut,
                         ::testing::Values("fandisk.obj", "bunny.off", "cow.off", "rocker-arm.obj", "halftunnel.off"),
                         [](const auto& info) { return std::string(info.param).substr(0, std::string(info.param).find_first_of(".-")); });

TEST(Cut, FandiskBeatsTheThesisStretch) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  const ParamResult r = parameterize(in.mesh);
  EXPECT_LE(r.metrics.l2_stretch, 1.257);  // seed thesis Table 4.2; measured 1.194
}

}  // namespace
}  // namespace uvbrush
