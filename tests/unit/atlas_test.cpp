// Repairs (non-manifold edges, bow-ties, zero-area and duplicate faces) and the atlas of a mesh
// with several parts: one chart each, packed into the unit square without overlap.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/param/pack.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush {
namespace {

using ::testing::HasSubstr;

TriMesh from_text(const std::string& obj) { return io::parse_obj(obj).mesh; }

// Two copies of `a`, the second shifted by `offset`, as one mesh.
TriMesh two_copies(const TriMesh& a, const Eigen::RowVector3d& offset) {
  TriMesh m;
  m.V.resize(2 * a.n_vertices(), 3);
  m.V.topRows(a.n_vertices()) = a.V;
  m.V.bottomRows(a.n_vertices()) = a.V.rowwise() + offset;
  m.F.resize(2 * a.n_faces(), 3);
  m.F.topRows(a.n_faces()) = a.F;
  m.F.bottomRows(a.n_faces()) = a.F.array() + a.n_vertices();
  return m;
}

// The chart of every UV triangle's face, rasterised at texel centres of an s x s grid: the number
// of texels two different charts both cover (0 when the atlas has no overlap).
int overlapping_texels(const TriMesh& mesh, const UvMap& uv, const std::vector<int>& chart_of_face, int s) {
  std::vector<int> owner(static_cast<size_t>(s) * s, -1);
  int overlaps = 0;
  for (int f = 0; f < mesh.n_faces(); ++f) {
    Eigen::Vector2d p[3];
    for (int k = 0; k < 3; ++k) p[k] = uv.uv.row(uv.F_uv(f, k)).transpose() * s;
    const double x0 = std::min({p[0].x(), p[1].x(), p[2].x()}), x1 = std::max({p[0].x(), p[1].x(), p[2].x()});
    const double y0 = std::min({p[0].y(), p[1].y(), p[2].y()}), y1 = std::max({p[0].y(), p[1].y(), p[2].y()});
    const auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
      return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    };
    const double area = cross(p[0], p[1], p[2]);
    for (int y = std::max(0, static_cast<int>(std::floor(y0 - 0.5))); y <= std::min(s - 1, static_cast<int>(std::ceil(y1))); ++y)
      for (int x = std::max(0, static_cast<int>(std::floor(x0 - 0.5))); x <= std::min(s - 1, static_cast<int>(std::ceil(x1))); ++x) {
        const Eigen::Vector2d c(x + 0.5, y + 0.5);
        const double a = cross(p[1], p[2], c) / area, b = cross(p[2], p[0], c) / area, g = cross(p[0], p[1], c) / area;
        if (!(a > 0 && b > 0 && g > 0)) continue;  // strictly inside: shared edges are no overlap
        int& o = owner[static_cast<size_t>(y) * s + x];
        if (o >= 0 && o != chart_of_face[f]) ++overlaps;
        o = chart_of_face[f];
      }
  }
  return overlaps;
}

// chart of each face of an atlas map: the part its parent face belongs to
std::vector<int> chart_of_faces(const Project& project, const ParamResult& r) {
  const TriMesh& m = project.mesh();
  std::vector<int> root(static_cast<size_t>(m.n_vertices()));
  for (size_t i = 0; i < root.size(); ++i) root[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (root[x] != x) x = root[x] = root[root[x]];
    return x;
  };
  for (int f = 0; f < m.n_faces(); ++f)
    for (int k = 1; k < 3; ++k) root[std::max(find(m.F(f, 0)), find(m.F(f, k)))] = std::min(find(m.F(f, 0)), find(m.F(f, k)));
  std::vector<int> out(static_cast<size_t>(r.mesh.n_faces()));
  for (int f = 0; f < r.mesh.n_faces(); ++f) out[f] = find(m.F(r.face_parent[f], 0));
  return out;
}

void expect_valid_atlas(const Project& project, const ParamResult& r, const std::string& name) {
  EXPECT_EQ(r.metrics.flipped, 0) << name;
  EXPECT_EQ(r.metrics.degenerate_uv, 0) << name;
  EXPECT_GE(r.uv.uv.minCoeff(), 0.0) << name;
  EXPECT_LE(r.uv.uv.maxCoeff(), 1.0) << name;
  EXPECT_EQ(overlapping_texels(r.mesh, r.uv, chart_of_faces(project, r), 1024), 0) << name;
  double area = 0, uv = 0;
  for (const ChartReport& c : r.charts) area += c.area_share, uv += c.uv_share;
  EXPECT_NEAR(area, 1.0, 1e-9) << name;
  EXPECT_NEAR(uv, 1.0, 1e-9) << name;
  for (const ChartReport& c : r.charts) EXPECT_NEAR(c.uv_share, c.area_share, 1e-9 + 1e-9 * c.area_share) << name;
  EXPECT_GT(r.packing_efficiency, 0.3) << name;
  EXPECT_LE(r.packing_efficiency, 1.0) << name;
}

TEST(Repair, BowTieVertexIsSplitIntoOneVertexPerFan) {
  // two triangles touching at vertex 1 (0-based 0)
  const TriMesh m = from_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv -1 0 0\nv 0 -1 0\nf 1 2 3\nf 1 4 5\n");
  EXPECT_FALSE(validate(m).manifold);
  const RepairResult r = prepare_mesh(m);
  EXPECT_TRUE(r.report.manifold);
  EXPECT_EQ(r.report.components, 2);
  ASSERT_EQ(r.records.size(), 1u);
  EXPECT_EQ(r.records[0].kind, "non_manifold_vertex");
  EXPECT_EQ(r.records[0].where, std::vector<int>{0});
  EXPECT_EQ(r.records[0].vertices_added, 1);
  ASSERT_EQ(r.mesh.n_vertices(), 6);
  EXPECT_EQ(r.vertex_source[5], 0);
  EXPECT_EQ(r.mesh.F(0, 0), 0);  // the first face's fan keeps the vertex
  EXPECT_EQ(r.mesh.F(1, 0), 5);
  EXPECT_THROW(prepare_mesh(m, {.split_nonmanifold = false}), InvalidInput);
}

TEST(Repair, EdgeWithThreeFacesIsSplitIntoManifoldSheets) {
  // a book of three pages on the edge (0, 1)
  const TriMesh m = from_text("v 0 0 0\nv 0 0 1\nv 1 0 0\nv 0 1 0\nv -1 -1 0\nf 1 2 3\nf 2 1 4\nf 1 2 5\n");
  const MeshReport before = validate(m);
  EXPECT_FALSE(before.manifold);
  const RepairResult r = prepare_mesh(m);
  EXPECT_TRUE(r.report.manifold);
  ASSERT_FALSE(r.records.empty());
  EXPECT_EQ(r.records[0].kind, "non_manifold_edge");
  EXPECT_EQ(r.records[0].count, 1);
  EXPECT_EQ(r.mesh.n_faces(), 3);
  EXPECT_EQ(r.mesh.n_vertices(), 5 + r.records[0].vertices_added);
  for (int v = 5; v < r.mesh.n_vertices(); ++v) EXPECT_TRUE(r.mesh.V.row(v) == m.V.row(r.vertex_source[v]));
  // and the pages map, as an atlas when they came apart
  Project p(m);
  const auto map = p.map();
  EXPECT_EQ(map->metrics.flipped, 0);
  EXPECT_GE(map->uv.uv.minCoeff(), 0.0);
  EXPECT_LE(map->uv.uv.maxCoeff(), 1.0);
}

TEST(Repair, ZeroAreaFacesAreDroppedAndSelectionsStayInInputIds) {
  TriMesh m = generate_grid(8);
  const int nf = m.n_faces();
  // a sliver: a face whose three corners are collinear, appended after the grid's
  m.V.conservativeResize(m.n_vertices() + 3, 3);
  m.V.row(m.n_vertices() - 3) << 0.2, 2.0, 0;
  m.V.row(m.n_vertices() - 2) << 0.4, 2.0, 0;
  m.V.row(m.n_vertices() - 1) << 0.6, 2.0, 0;
  m.F.conservativeResize(nf + 1, 3);
  m.F.row(nf) << m.n_vertices() - 3, m.n_vertices() - 2, m.n_vertices() - 1;
  Project p(m);
  ASSERT_EQ(p.prepared().records.size(), 1u);
  EXPECT_EQ(p.prepared().records[0].kind, "zero_area");
  EXPECT_EQ(p.prepared().records[0].where, std::vector<int>{nf});
  EXPECT_EQ(p.parts(), 1);
  EXPECT_EQ(p.prepared_faces_of({nf}).size(), 0u);  // a dropped face's id is known and selects nothing
  const auto map = p.map();
  EXPECT_NEAR(map->metrics.l2_stretch, 1.0, 1e-9);
  EXPECT_THROW(Project(m, {.drop_degenerate = false}), InvalidInput);
}

TEST(Repair, NonOrientablePartIsRefusedByName) {
  // a Moebius strip of 5 quads
  std::string obj;
  const int n = 5;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265358979 * i / n, w = 0.3 * std::cos(a / 2), h = 0.3 * std::sin(a / 2);
    obj += "v " + std::to_string((1 + w) * std::cos(a)) + " " + std::to_string((1 + w) * std::sin(a)) + " " + std::to_string(h) + "\n";
    obj += "v " + std::to_string((1 - w) * std::cos(a)) + " " + std::to_string((1 - w) * std::sin(a)) + " " + std::to_string(-h) + "\n";
  }
  for (int i = 0; i < n; ++i) {
    int a = 2 * i + 1, b = 2 * i + 2, c = 2 * ((i + 1) % n) + 1, d = 2 * ((i + 1) % n) + 2;
    if (i == n - 1) std::swap(c, d);  // the half twist
    obj += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(d) + "\n";
    obj += "f " + std::to_string(a) + " " + std::to_string(d) + " " + std::to_string(c) + "\n";
  }
  try {
    Project p(from_text(obj));
    FAIL() << "a Moebius strip has no orientation";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("not orientable"));
    EXPECT_THAT(e.what(), HasSubstr("face"));
  }
}

TEST(Pack, ChartsGetTheirAreaShareAndTheGutter) {
  std::vector<ChartToPack> charts;
  for (int i = 0; i < 10; ++i) charts.push_back({{0, 0}, {1, 1}, 1.0 + i, 1.0});
  const PackOptions o{.texture_size = 256, .gutter_texels = 4};
  const PackResult r = pack_charts(charts, o);
  const double g = o.gutter_texels / o.texture_size;
  double total = 0;
  for (int i = 0; i < 10; ++i) total += charts[i].area_3d;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector2d lo = r.offset[i], hi = r.offset[i] + Eigen::Vector2d::Constant(r.scale[i]);
    EXPECT_GE(lo.minCoeff(), 0.5 * g - 1e-12);
    EXPECT_LE(hi.maxCoeff(), 1 - 0.5 * g + 1e-12);
    EXPECT_NEAR(r.scale[i] * r.scale[i] / charts[i].area_3d, r.scale[0] * r.scale[0] / charts[0].area_3d, 1e-12);
    for (int j = 0; j < i; ++j) {  // boxes at least a gutter apart on one axis
      const Eigen::Vector2d lo2 = r.offset[j], hi2 = r.offset[j] + Eigen::Vector2d::Constant(r.scale[j]);
      const double gap = std::max({lo.x() - hi2.x(), lo2.x() - hi.x(), lo.y() - hi2.y(), lo2.y() - hi.y()});
      EXPECT_GE(gap, g - 1e-12) << i << " " << j;
    }
  }
  EXPECT_GT(r.efficiency, 0.5);
  EXPECT_THROW(pack_charts({}), InvalidInput);
  EXPECT_THROW(pack_charts({{{0, 0}, {0, 1}, 1, 1}}), InvalidInput);
}

TEST(Atlas, TwoPartsMapAsTwoChartsAndTheRestIsRefusedClearly) {
  const TriMesh cube = generate_cube(6), torus = generate_torus(24);
  TriMesh m = two_copies(cube, {5, 0, 0});
  Project p(m);
  EXPECT_EQ(p.parts(), 2);
  const auto r = p.map();
  ASSERT_EQ(r->charts.size(), 2u);
  expect_valid_atlas(p, *r, "two cubes");
  EXPECT_NEAR(r->charts[0].area_share, 0.5, 1e-9);
  // each chart as good as the part alone (the same pipeline, scale-free L2)
  Project alone(cube);
  EXPECT_NEAR(r->charts[0].metrics.l2_stretch, alone.map()->metrics.l2_stretch, 1e-9);
  // the vertex list: the input's vertices first, in order
  EXPECT_TRUE(r->mesh.V.topRows(m.n_vertices()) == m.V);
  try {
    p.assist({{0, 1, 2}, {}});
    FAIL() << "assist on two parts";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("2 parts"));
  }
  // one geometry image per part, each closed as its part is, with its grid UVs in its chart's box
  RemeshOptions ro;
  ro.grid = 17;
  const auto rm = p.remesh(MapSlot::Initial, ro);
  ASSERT_EQ(rm->parts.size(), 2u);
  EXPECT_EQ(rm->check.components, 2);
  EXPECT_TRUE(rm->check.manifold);
  EXPECT_EQ(rm->check.boundary_loops, 0);
  EXPECT_EQ(rm->check.genus, 0);
  EXPECT_TRUE(rm->topology_kept);
  EXPECT_EQ(rm->remesh.raw.n_vertices(), 2 * 17 * 17);
  ASSERT_TRUE(rm->hausdorff.has_value());
  EXPECT_LT(rm->hausdorff->max, 0.05 * rm->hausdorff->diag);
  EXPECT_GE(rm->remesh.stitched_uv.uv.minCoeff(), 0.0);
  EXPECT_LE(rm->remesh.stitched_uv.uv.maxCoeff(), 1.0);
  // the atlas written and read back is adopted part by part and remeshes alike
  const io::LoadedMesh back = io::parse_obj(io::obj_text(r->mesh, &r->uv));
  Project again(back.mesh);
  const auto adopted = again.adopt_map(back.mesh, *back.uv);
  EXPECT_EQ(adopted->charts.size(), 2u);
  EXPECT_NEAR(adopted->metrics.l2_stretch, r->metrics.l2_stretch, 1e-9);
  const auto rm2 = again.remesh(MapSlot::Initial, ro);
  EXPECT_EQ(rm2->remesh.stitched.n_vertices(), rm->remesh.stitched.n_vertices());
  EXPECT_LT((rm2->remesh.stitched.V - rm->remesh.stitched.V).cwiseAbs().maxCoeff(), 1e-9);
  // a seam joining two parts is named
  ParamOptions o;
  o.cut.seams = {{0, cube.n_vertices()}};
  try {
    p.map(o);
    FAIL() << "a seam across parts";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("joins two parts"));
  }
  // a torus and a cube of different sizes: area shares follow the surface areas
  TriMesh tc;
  tc.V.resize(cube.n_vertices() + torus.n_vertices(), 3);
  tc.V << cube.V, (torus.V * 3).rowwise() + Eigen::RowVector3d(10, 0, 0);
  tc.F.resize(cube.n_faces() + torus.n_faces(), 3);
  tc.F << cube.F, torus.F.array() + cube.n_vertices();
  Project q(tc);
  const auto t = q.map();
  expect_valid_atlas(q, *t, "cube and torus");
  EXPECT_TRUE(t->charts[1].was_cut);
  EXPECT_EQ(t->charts[1].genus, 1);
}


TEST(Disk, EarTrianglesMapOnTheSquareWithoutAugmentation) {
  // a planar fan disk (an ellipse) with two ear triangles on its boundary: a triangle with two
  // boundary edges, whose chord the square's corners cannot always avoid
  const int n = 40;
  TriMesh m;
  m.V.resize(n + 3, 3);
  m.F.resize(n + 2, 3);
  for (int i = 0; i < n; ++i) m.V.row(i) << 2 * std::cos(2 * M_PI * i / n), std::sin(2 * M_PI * i / n), 0;
  m.V.row(n) << 0, 0, 0;
  for (int i = 0; i < n; ++i) m.F.row(i) << n, i, (i + 1) % n;
  for (int e = 0; e < 2; ++e) {
    const int at = e * n / 2;
    const double a = 2 * M_PI * (at + 0.5) / n;
    m.V.row(n + 1 + e) << 2.3 * std::cos(a), 1.15 * std::sin(a), 0;
    m.F.row(n + e) << at, n + 1 + e, (at + 1) % n;
  }
  Project p(m);
  ParamOptions o;
  const auto r = p.map(o);
  EXPECT_FALSE(r->was_cut);
  EXPECT_EQ(r->options.domain, Domain::Square);
  EXPECT_EQ(r->metrics.flipped, 0);
  EXPECT_LT(r->metrics.l2_stretch, 1.5);
}

TEST(Disk, NearlyClosedDiskIsAugmentedByDefault) {
  // a sphere with a small hole at a pole: one short boundary loop on a closed-like surface
  const TriMesh sphere = generate_sphere(12);
  std::vector<int> keep;
  for (int f = 0; f < sphere.n_faces(); ++f) {
    const Eigen::RowVector3d c = (sphere.V.row(sphere.F(f, 0)) + sphere.V.row(sphere.F(f, 1)) + sphere.V.row(sphere.F(f, 2))) / 3;
    if ((c.normalized() - Eigen::RowVector3d(0, 0, 1)).norm() > 0.12) keep.push_back(f);
  }
  ASSERT_LT(static_cast<int>(keep.size()), sphere.n_faces());
  TriMesh m;
  m.V = sphere.V;
  m.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = sphere.F.row(keep[i]);
  Project p(m);
  ASSERT_EQ(p.prepared().report.boundary_loops, 1);
  const auto r = p.map();
  ParamOptions plain;
  plain.cut.augment = 0;
  Project q(m);
  const auto as_disk = q.map(plain);
  EXPECT_FALSE(as_disk->was_cut);
  EXPECT_TRUE(r->was_cut);
  EXPECT_LT(r->metrics.l2_stretch, as_disk->metrics.l2_stretch);
  EXPECT_EQ(r->metrics.flipped, 0);
  const auto w = p.warnings();
  ASSERT_FALSE(w.empty());
  EXPECT_THAT(w.back(), HasSubstr("boundary is short"));
  // a flat disk is not: mapped as it is
  Project flat(generate_grid(8));
  EXPECT_FALSE(flat.map()->was_cut);
}

class SharedAtlas : public ::testing::TestWithParam<const char*> {};

// Every shared mesh maps: 0 flips, charts in [0, 1]^2 without overlap (rasterised at 1024^2),
// the input's vertices first; suzanne and truck with their repairs recorded, as atlases.
TEST_P(SharedAtlas, MapsWithoutFlipsOrOverlap) {
  UVBRUSH_LOAD_SHARED(in, GetParam());
  Project p(in.mesh);
  const std::string name = GetParam();
  const bool broken = name == "suzanne.obj" || name == "truck.obj";
  if (broken) {
    EXPECT_FALSE(p.prepared().records.empty()) << name;
    EXPECT_GT(p.parts(), 1);
  }
  const auto r = p.map();
  EXPECT_EQ(r->metrics.flipped, 0) << name;
  EXPECT_GE(r->uv.uv.minCoeff(), 0.0) << name;
  EXPECT_LE(r->uv.uv.maxCoeff(), 1.0) << name;
  EXPECT_TRUE(r->mesh.V.topRows(in.mesh.n_vertices()) == in.mesh.V) << name;
  if (p.parts() > 1) {
    ASSERT_EQ(static_cast<int>(r->charts.size()), p.parts());
    expect_valid_atlas(p, *r, name);
  } else {
    EXPECT_TRUE(r->charts.empty());
  }
}

INSTANTIATE_TEST_SUITE_P(Meshes, SharedAtlas,
                         ::testing::Values("suzanne.obj", "truck.obj", "armadillo.obj", "bumpy-cube.obj", "cube.obj", "face.obj",
                                           "fandisk.obj", "lilium.obj", "rocker-arm.obj", "sphere.obj", "3holes.off", "beetle.off",
                                           "bunny.off", "camelhead.off", "cheburashka.off", "cow.off", "decimated-knight.off",
                                           "fertility.off", "halftunnel.off"),
                         [](const auto& info) {
                           std::string s = info.param;
                           std::replace(s.begin(), s.end(), '.', '_');
                           std::replace(s.begin(), s.end(), '-', '_');
                           return s;
                         });

}  // namespace
}  // namespace uvbrush
