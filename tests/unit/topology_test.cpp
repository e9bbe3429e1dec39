#include <set>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>

#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/geometry.h"
#include "uvbrush/mesh/validate.h"

namespace uvbrush {
namespace {

struct TopologyCase {
  const char* name;
  int genus;
  int loops;
};

class SharedTopology : public ::testing::TestWithParam<TopologyCase> {};

TEST_P(SharedTopology, GenusAndLoopsMatchTheMeshReadme) {
  const TopologyCase c = GetParam();
  UVBRUSH_LOAD_SHARED(in, c.name);
  const MeshReport r = validate(in.mesh);
  ASSERT_TRUE(r.manifold) << c.name;
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(*r.genus, c.genus);
  EXPECT_EQ(*r.boundary_loops, c.loops);
  // Gauss-Bonnet on the angle defect: sum K = 2 pi chi.
  const Connectivity conn(in.mesh.F, in.mesh.n_vertices());
  const double sum = angle_defect(in.mesh, conn).sum();
  EXPECT_NEAR(sum, 2 * std::numbers::pi * conn.euler_characteristic(), 1e-9 * in.mesh.n_vertices());
}

INSTANTIATE_TEST_SUITE_P(Meshes, SharedTopology,
                         ::testing::Values(TopologyCase{"3holes.off", 3, 0}, TopologyCase{"fertility.off", 4, 0},
                                           TopologyCase{"rocker-arm.obj", 1, 0}, TopologyCase{"fandisk.obj", 0, 0},
                                           TopologyCase{"bunny.off", 0, 0}, TopologyCase{"camelhead.off", 0, 1},
                                           TopologyCase{"face.obj", 0, 1}, TopologyCase{"lilium.obj", 0, 1},
                                           TopologyCase{"halftunnel.off", 0, 3}, TopologyCase{"beetle.off", 0, 11},
                                           TopologyCase{"sphere.obj", 0, 0}, TopologyCase{"cube.obj", 0, 0}),
                         [](const auto& info) {
                           std::string s = info.param.name;
                           for (char& ch : s) if (!isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });

TEST(SharedCounts, FandiskHasTheThesisVertexCount) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  EXPECT_EQ(in.mesh.n_vertices(), 6475);
  EXPECT_EQ(in.mesh.n_faces(), 12946);
}

TEST(SharedCounts, BadInputMeshesAreReportedNonManifoldAndRepaired) {
  {
    UVBRUSH_LOAD_SHARED(in, "suzanne.obj");
    const MeshReport r = validate(in.mesh);
    EXPECT_FALSE(r.manifold);
    EXPECT_EQ(r.components, 3);
    const RepairResult fixed = prepare_mesh(in.mesh);
    EXPECT_TRUE(fixed.report.manifold);
    EXPECT_EQ(fixed.report.components, 4);  // the split edge was a lone face's hinge
    std::set<std::string> kinds;
    for (const RepairRecord& rec : fixed.records) kinds.insert(rec.kind);
    EXPECT_TRUE(kinds.count("duplicate_face") && kinds.count("non_manifold_edge"));
    EXPECT_THROW(prepare_mesh(in.mesh, {.drop_degenerate = false, .split_nonmanifold = false}), InvalidInput);
  }
  {
    UVBRUSH_LOAD_SHARED(in, "truck.obj");
    const MeshReport r = validate(in.mesh);
    EXPECT_FALSE(r.manifold);
    EXPECT_EQ(r.components, 50);
    const RepairResult fixed = prepare_mesh(in.mesh);
    EXPECT_TRUE(fixed.report.manifold);
    EXPECT_EQ(fixed.mesh.n_faces(), in.mesh.n_faces());
    ASSERT_FALSE(fixed.records.empty());
    EXPECT_EQ(fixed.records[0].kind, "non_manifold_edge");
    EXPECT_EQ(fixed.records[0].count, 54);
    // the copies follow the input's vertices, each at its source's position
    ASSERT_EQ(fixed.vertex_source.size(), static_cast<size_t>(fixed.mesh.n_vertices()));
    EXPECT_TRUE(fixed.mesh.V.topRows(in.mesh.n_vertices()) == in.mesh.V);
    for (int v = in.mesh.n_vertices(); v < fixed.mesh.n_vertices(); ++v)
      EXPECT_TRUE(fixed.mesh.V.row(v) == in.mesh.V.row(fixed.vertex_source[v]));
    try {
      prepare_mesh(in.mesh, {.split_nonmanifold = false});
      FAIL() << "truck must be refused with the split off";
    } catch (const InvalidInput& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("non-manifold edge"));
      EXPECT_THAT(e.what(), ::testing::HasSubstr("split-non-manifold repair is off"));
    }
  }
}

TEST(Generate, CubeIsTheThesisCube) {
  const TriMesh m = generate_cube(30);
  EXPECT_EQ(m.n_vertices(), 5402);
  EXPECT_EQ(m.n_faces(), 10800);
  const MeshReport r = validate(m);
  EXPECT_TRUE(r.manifold);
  EXPECT_TRUE(r.problems.empty());
  EXPECT_EQ(*r.genus, 0);
  // Outward orientation: positive signed volume 8 for [-1, 1]^3.
  double vol = 0;
  for (int f = 0; f < m.n_faces(); ++f)
    vol += Eigen::Vector3d(m.V.row(m.F(f, 0))).dot(Eigen::Vector3d(m.V.row(m.F(f, 1))).cross(Eigen::Vector3d(m.V.row(m.F(f, 2))))) / 6;
  EXPECT_NEAR(vol, 8.0, 1e-9);
  // 12 cube edges of 30 segments each are sharp at 30 degrees; nothing else.
  const Connectivity conn(m.F, m.n_vertices());
  EXPECT_EQ(sharp_edges(m, conn, 30 * std::numbers::pi / 180).size(), 12u * 30u);
}

TEST(Generate, TorusSphereGridTopology) {
  const MeshReport torus = validate(generate_torus(24));
  EXPECT_EQ(*torus.genus, 1);
  EXPECT_EQ(*torus.boundary_loops, 0);
  const TriMesh s = generate_sphere(6);
  EXPECT_EQ(s.n_vertices(), 4 * 36 + 2);
  EXPECT_EQ(*validate(s).genus, 0);
  const MeshReport grid = validate(generate_grid(5));
  EXPECT_EQ(*grid.boundary_loops, 1);
  EXPECT_EQ(*grid.euler_characteristic, 1);
}

TEST(Validate, NamesEachProblem) {
  TriMesh m = generate_grid(2);
  m.F.conservativeResize(m.F.rows() + 1, 3);
  m.F.row(m.F.rows() - 1) << 0, 0, 1;  // repeated vertex: repaired by dropping
  MeshReport r = validate(m);
  ASSERT_FALSE(r.problems.empty());
  EXPECT_EQ(r.problems[0].kind, ProblemKind::RepeatedVertex);
  EXPECT_FALSE(r.problems[0].fatal);
  EXPECT_EQ(prepare_mesh(m).mesh.n_faces(), 8);

  TriMesh flipped = generate_grid(3);
  std::swap(flipped.F(4, 1), flipped.F(4, 2));
  r = validate(flipped);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].kind, ProblemKind::InconsistentOrientation);
  EXPECT_TRUE(r.manifold);
  const RepairResult fixed = prepare_mesh(flipped);
  EXPECT_TRUE(validate(fixed.mesh).problems.empty());

  TriMesh zero = generate_grid(2);
  zero.V.row(4) = zero.V.row(0);  // collapses faces onto a line
  zero.V.row(4) << 0.0, 0.0, 0.0;
  EXPECT_THROW(prepare_mesh(zero, {.drop_degenerate = false}), InvalidInput);
  const RepairResult no_zero = prepare_mesh(zero);
  ASSERT_FALSE(no_zero.records.empty());
  EXPECT_EQ(no_zero.records[0].kind, "zero_area");
  EXPECT_EQ(no_zero.mesh.n_faces() + no_zero.records[0].count, zero.n_faces());

  TriMesh nan = generate_grid(2);
  nan.V(1, 1) = std::numeric_limits<double>::quiet_NaN();
  r = validate(nan);
  EXPECT_EQ(r.problems[0].kind, ProblemKind::NonFinite);

  TriMesh unref = generate_grid(2);
  unref.V.conservativeResize(unref.V.rows() + 1, 3);
  unref.V.row(unref.V.rows() - 1) << 5, 5, 5;
  r = validate(unref);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].kind, ProblemKind::UnreferencedVertices);
  EXPECT_NO_THROW(prepare_mesh(unref));

  TriMesh empty;
  EXPECT_EQ(validate(empty).problems[0].kind, ProblemKind::Empty);
}

TEST(Connectivity, BoundaryLoopHasInteriorOnTheLeft) {
  const TriMesh g = generate_grid(4);
  const Connectivity conn(g.F, g.n_vertices());
  ASSERT_EQ(conn.n_boundary_loops(), 1);
  const auto& loop = conn.boundary_loops()[0];
  EXPECT_EQ(loop.size(), 16u);
  double area2 = 0;  // shoelace: positive for a counter-clockwise loop
  for (size_t i = 0; i < loop.size(); ++i) {
    const auto a = g.V.row(loop[i]), b = g.V.row(loop[(i + 1) % loop.size()]);
    area2 += a.x() * b.y() - b.x() * a.y();
  }
  EXPECT_NEAR(area2, 2.0, 1e-12);
}

}  // namespace
}  // namespace uvbrush
