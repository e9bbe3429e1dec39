#include <gtest/gtest.h>

#include <cmath>

#include "test_meshes.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/errors.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/metrics/stretch_metrics.h"

namespace uvbrush {
namespace {

TriMesh one_triangle() {
  TriMesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  return m;
}

TEST(Metrics, HandComputedFace) {
  // ALGORITHMS.md section 14: UV (0,0),(2,0),(0,1): Gamma = 1, gamma = 0.5.
  const TriMesh m = one_triangle();
  UvMap uv;
  uv.uv.resize(3, 2);
  uv.uv << 0, 0, 2, 0, 0, 1;
  uv.F_uv = m.F;
  const FaceStretch s = face_stretch(m, uv);
  EXPECT_NEAR(s.sigma_max(0), 1.0, 1e-12);
  EXPECT_NEAR(s.sigma_min(0), 0.5, 1e-12);
  EXPECT_NEAR(s.l2(0), std::sqrt(0.625), 1e-12);
  const UvMetrics r = uv_metrics(m, uv);
  EXPECT_NEAR(r.l2_stretch, std::sqrt(1.25), 1e-9);
  EXPECT_NEAR(r.linf_stretch, std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(r.mips, 0.5 * (2 + 0.5), 1e-12);
}

TEST(Metrics, IsometricFlatteningIsOptimal) {
  const TriMesh g = generate_grid(6);
  UvMap uv;
  uv.uv = g.V.leftCols(2);
  uv.F_uv = g.F;
  const UvMetrics r = uv_metrics(g, uv);
  EXPECT_NEAR(r.l2_stretch, 1.0, 1e-12);
  EXPECT_NEAR(r.linf_stretch, 1.0, 1e-12);
  EXPECT_NEAR(r.edge_distortion, 0.0, 1e-12);
  EXPECT_NEAR(r.angle_distortion, 0.0, 1e-12);
  EXPECT_NEAR(r.area_distortion, 0.0, 1e-12);
  EXPECT_EQ(r.flipped, 0);
}

TEST(Metrics, KnownAffineMapAndScaleInvariance) {
  // UV = diag(3, 0.5) x: the Jacobian d(xyz)/d(uv) has singular values 2 and 1/3.
  const TriMesh g = generate_grid(4);
  UvMap uv;
  uv.uv.resize(g.n_vertices(), 2);
  for (int v = 0; v < g.n_vertices(); ++v) uv.uv.row(v) << 3 * g.V(v, 0), 0.5 * g.V(v, 1);
  uv.F_uv = g.F;
  const FaceStretch s = face_stretch(g, uv);
  for (int f = 0; f < g.n_faces(); ++f) {
    EXPECT_NEAR(s.sigma_max(f), 2.0, 1e-12);
    EXPECT_NEAR(s.sigma_min(f), 1.0 / 3, 1e-12);
  }
  const UvMetrics r = uv_metrics(g, uv);
  UvMap scaled = uv;
  scaled.uv *= 1e-3;
  const UvMetrics r2 = uv_metrics(g, scaled);
  EXPECT_NEAR(r.l2_stretch, r2.l2_stretch, 1e-9 * r.l2_stretch);
  EXPECT_NEAR(r.linf_stretch, r2.linf_stretch, 1e-9 * r.linf_stretch);
  // Normalised: sqrt((4 + 1/9)/2) * sqrt(1.5 * 1) = L2 of diag(2, 1/3) times sqrt(area ratio).
  EXPECT_NEAR(r.l2_stretch, std::sqrt((4 + 1.0 / 9) / 2) * std::sqrt(1.5), 1e-9);
  EXPECT_GE(r.linf_stretch, r.l2_stretch);
  EXPECT_GE(r.l2_stretch, 1.0);
}

TEST(Metrics, FlippedAndDegenerateAreCounted) {
  const TriMesh g = generate_grid(3);
  UvMap uv;
  uv.uv = g.V.leftCols(2);
  uv.F_uv = g.F;
  std::swap(uv.F_uv(2, 1), uv.F_uv(2, 2));  // mirror one face's UV corners
  UvMetrics r = uv_metrics(g, uv);
  EXPECT_EQ(r.flipped, 1);
  EXPECT_EQ(r.degenerate_uv, 0);
  uv.F_uv(5, 1) = uv.F_uv(5, 0);  // zero UV area
  r = uv_metrics(g, uv);
  EXPECT_EQ(r.degenerate_uv, 1);
  EXPECT_EQ(r.faces, g.n_faces());
}

TEST(Metrics, SharedMeshesWithUvs) {
  {
    UVBRUSH_LOAD_SHARED(in, "cube.obj");
    ASSERT_TRUE(in.uv.has_value());
    const UvMetrics r = uv_metrics(in.mesh, *in.uv);
    // Each cube face is an undistorted square chart.
    EXPECT_NEAR(r.l2_stretch, 1.0, 1e-9);
    EXPECT_EQ(r.flipped, 0);
  }
  {
    UVBRUSH_LOAD_SHARED(in, "sphere.obj");
    ASSERT_TRUE(in.uv.has_value());
    const UvMetrics r = uv_metrics(in.mesh, *in.uv);
    EXPECT_EQ(r.faces, 760);
    EXPECT_EQ(r.flipped, 0);
    EXPECT_NEAR(r.l2_stretch, 1.1739, 1e-3);  // regression: a latitude-longitude map
    EXPECT_GT(r.linf_stretch, r.l2_stretch);
  }
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TEST(Hausdorff, ProgressBetweenBlocksCanCancelALongMeasure) {
  // Issue 19 item 8: a 20M-sample measure had no point where a job's time limit could stop it.
  const TriMesh a = generate_sphere(6), b = generate_sphere(7);
  HausdorffOptions o;
  o.samples = 3'000'000;
  std::vector<double> seen;
  o.on_progress = [&](double f) { seen.push_back(f); };
  const HausdorffResult full = hausdorff(a, b, o);
  ASSERT_GE(seen.size(), 4u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_LT(seen.back(), 1.0);
  o.on_progress = {};
  EXPECT_EQ(hausdorff(a, b, o).max, full.max) << "blocks do not change the figures";
  int calls = 0;
  o.on_progress = [&](double) {
    if (++calls == 2) throw std::runtime_error("cancelled");
  };
  EXPECT_THROW(hausdorff(a, b, o), std::runtime_error);
  EXPECT_EQ(calls, 2);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

// Issue 21: the default count is Metro's 10 x max faces capped at 2^20 per direction, and the
// faces of the largest distances are sampled again, so that the max does not depend on the cap
// nor on the seed as much as Metro's full count does.
TEST(Hausdorff, TheSampleCapKeepsTheMeanAndTheRefinementFindsTheMax) {
  const TriMesh a = generate_sphere(48), b = generate_sphere(5);  // a fine and a coarse sphere
  HausdorffOptions full;
  full.max_samples = 100'000'000;
  full.refine_faces = 0;
  HausdorffOptions capped;
  capped.max_samples = 20'000;
  capped.refine_faces = 0;
  HausdorffOptions refined = capped;
  refined.refine_faces = 64;
  const HausdorffResult f = hausdorff(a, b, full), c = hausdorff(a, b, capped), r = hausdorff(a, b, refined);
  EXPECT_GT(f.a_to_b.samples, 10L * a.n_faces());
  EXPECT_LT(c.a_to_b.samples, f.a_to_b.samples / 4);
  EXPECT_NEAR(c.mean, f.mean, 0.01 * f.mean) << "the mean is an area integral: 20k samples hold it to 1 %";
  EXPECT_EQ(r.mean, c.mean) << "the refinement touches the max only";
  EXPECT_GE(r.max, c.max);
  EXPECT_GE(r.max, f.max * (1 - 1e-3)) << "the refined max is at least the full count's";
  EXPECT_GT(r.a_to_b.samples, c.a_to_b.samples);
  HausdorffOptions bad;
  bad.refine_samples = 0;
  EXPECT_THROW(hausdorff(a, b, bad), InvalidOption);
  bad = {};
  bad.refine_faces = 1 << 16;
  bad.refine_samples = 1 << 16;
  EXPECT_THROW(hausdorff(a, b, bad), InvalidOption) << "2^32 refinement points would not fit";
}

// A max inside a face, far from every vertex and edge: one face of a coarse sphere measured
// against a fine one bulges most at its centre. With one area sample the sampled max misses it;
// the refinement finds it to within the grid's spacing (a dense count is the reference).
TEST(Hausdorff, TheRefinementFindsAMaxInsideAFace) {
  const TriMesh coarse = generate_sphere(2), fine = generate_sphere(32);
  HausdorffOptions dense;
  dense.faces_a = {0};
  dense.samples = 200'000;
  dense.refine_faces = 0;
  HausdorffOptions one = dense;
  one.samples = 1;
  HausdorffOptions refined = one;
  refined.refine_faces = 64;
  const double d = hausdorff(coarse, fine, dense).max, s = hausdorff(coarse, fine, one).max,
               r = hausdorff(coarse, fine, refined).max;
  EXPECT_LT(s, 0.9 * d) << "one sample (and the face's vertices) misses the bulge";
  EXPECT_NEAR(r, d, 2e-3 * d);
}

}  // namespace
}  // namespace uvbrush
