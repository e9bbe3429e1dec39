// Seam controls of the cut (CutOptions::avoid_edges, CutOptions::seams, RegionSets seam keys),
// the remesh's grid UVs, and the shape generator by name.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <iostream>
#include <set>

#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush {
namespace {

// The diagonal of each quad of a generated cube (faces 2i and 2i+1 are one quad).
std::vector<std::array<int, 2>> quad_diagonals(const TriMesh& m) {
  std::vector<std::array<int, 2>> out;
  for (int f = 0; f + 1 < m.n_faces(); f += 2) {
    std::vector<int> shared;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (m.F(f, i) == m.F(f + 1, j)) shared.push_back(m.F(f, i));
    EXPECT_EQ(shared.size(), 2u);
    out.push_back({shared[0], shared[1]});
  }
  return out;
}

int edge_of(const Connectivity& c, int a, int b) {
  for (int h : c.outgoing(a))
    if (c.to(h) == b) return c.edge(h);
  for (int h : c.outgoing(b))
    if (c.to(h) == a) return c.edge(h);
  return -1;
}

// Non-boundary cut edges with an endpoint on one of `faces`.
int cut_edges_touching(const TriMesh& m, const Connectivity& c, const std::vector<char>& is_cut, const std::vector<int>& faces) {
  std::vector<char> on(m.n_vertices(), 0);
  for (int f : faces)
    for (int k = 0; k < 3; ++k) on[m.F(f, k)] = 1;
  int n = 0;
  for (int e = 0; e < c.n_edges(); ++e) {
    const int h = c.edge_halfedge(e);
    n += is_cut[e] && !c.is_boundary_edge(e) && (on[c.from(h)] || on[c.to(h)]);
  }
  return n;
}

TEST(CutControls, AvoidedEdgesStayOffTheCut) {
  const TriMesh cube = generate_cube(10);
  const ParamResult plain = parameterize(cube);
  ParamOptions o;
  o.cut.avoid_edges = quad_diagonals(cube);
  const ParamResult kept = parameterize(cube, o);
  const Connectivity c(cube.F, cube.n_vertices());
  int diagonals_on_plain_cut = 0;
  for (const auto& [a, b] : o.cut.avoid_edges) diagonals_on_plain_cut += plain.cut.is_cut[edge_of(c, a, b)];
  EXPECT_GT(diagonals_on_plain_cut, 0);  // without the control the cut runs through quads
  EXPECT_EQ(kept.cut.avoided_cut, 0);
  for (const auto& [a, b] : o.cut.avoid_edges) EXPECT_FALSE(kept.cut.is_cut[edge_of(c, a, b)]);
  EXPECT_EQ(kept.metrics.flipped, 0);
  EXPECT_LT(kept.metrics.l2_stretch, 1.1 * plain.metrics.l2_stretch);
  std::cout << "[cube 10] diagonals on the cut " << diagonals_on_plain_cut << " -> 0, L2 " << plain.metrics.l2_stretch << " -> "
            << kept.metrics.l2_stretch << "\n";
}

TEST(CutControls, PairsThatAreNotEdgesAreRefused) {
  ParamOptions o;
  o.cut.avoid_edges = {{0, 500}};
  EXPECT_THROW(parameterize(generate_cube(6), o), InvalidInput);
  Project disk(generate_grid(6));  // a disk is not cut, but its pairs are still checked
  EXPECT_THROW(disk.map(o), InvalidInput);
  ParamOptions s;
  s.cut.seams = {{0, 100000}};
  EXPECT_THROW(parameterize(generate_cube(6), s), InvalidInput);
}

TEST(CutControls, SeamThatWouldCutAPieceOffIsRefused) {
  // On a plane grid the shortest path between opposite corners runs through the interior: on the
  // cut it would split the disk in two.
  const TriMesh grid = generate_grid(8);
  int a = 0, b = 0;  // the corners (0, 0) and (1, 1)
  for (int v = 0; v < grid.n_vertices(); ++v) {
    if (grid.V(v, 0) + grid.V(v, 1) < grid.V(a, 0) + grid.V(a, 1)) a = v;
    if (grid.V(v, 0) + grid.V(v, 1) > grid.V(b, 0) + grid.V(b, 1)) b = v;
  }
  ParamOptions o;
  o.cut.seams = {{a, b}};
  const ParamResult r = parameterize(grid, o);
  EXPECT_EQ(r.cut.seams_honoured, 0);
  EXPECT_THAT(r.cut.seams_refused, testing::ElementsAre(0));
  EXPECT_EQ(r.metrics.flipped, 0);
}

TEST(CutControls, UserSeamOnRockerArm) {
  UVBRUSH_LOAD_SHARED(in, "rocker-arm.obj");
  Project project(in.mesh);
  const TriMesh& m = project.mesh();
  const Connectivity c(m.F, m.n_vertices());
  const auto plain = project.map();
  // a seam from the vertex of least x to one 12 rings of edges away (the drawn stroke), and one
  // that runs across the whole part (it meets the cut: the edges that would close a loop are left out)
  int a = 0, far = 0;
  for (int v = 0; v < m.n_vertices(); ++v) {
    if (m.V(v, 0) < m.V(a, 0)) a = v;
    if (m.V(v, 0) > m.V(far, 0)) far = v;
  }
  std::vector<int> depth(m.n_vertices(), -1), queue{a};
  depth[a] = 0;
  int b = a;
  for (size_t q = 0; q < queue.size(); ++q)
    for (int h : c.outgoing(queue[q]))
      if (depth[c.to(h)] < 0) {
        depth[c.to(h)] = depth[queue[q]] + 1;
        queue.push_back(c.to(h));
        if (depth[c.to(h)] == 12) b = c.to(h);
      }
  RegionSets sets;
  sets.seams = {{a, b}};
  const auto seamed = project.map(project.seam_options({}, sets));
  EXPECT_EQ(seamed->cut.seams_honoured, 1);
  EXPECT_TRUE(seamed->cut.seams_refused.empty());
  EXPECT_GT(seamed->cut.cut_edges, plain->cut.cut_edges);
  EXPECT_EQ(seamed->metrics.flipped, 0);
  // both ends of the seam are on the cut: duplicated wedges or boundary of the disk
  std::set<int> on_cut;
  for (int e = 0; e < c.n_edges(); ++e)
    if (seamed->cut.is_cut[e]) on_cut.insert(c.from(c.edge_halfedge(e))), on_cut.insert(c.to(c.edge_halfedge(e)));
  EXPECT_TRUE(on_cut.count(a) && on_cut.count(b));
  EXPECT_LT(seamed->metrics.l2_stretch, 1.25 * plain->metrics.l2_stretch);
  sets.seams.push_back({a, far});
  const auto both = project.map(project.seam_options({}, sets));
  EXPECT_EQ(both->metrics.flipped, 0);
  EXPECT_EQ(both->cut.seams_honoured + static_cast<int>(both->cut.seams_refused.size()), 2);
  std::cout << "[rocker-arm] across the part: honoured " << both->cut.seams_honoured << " of 2, cut edges " << both->cut.cut_edges
            << ", L2 " << both->metrics.l2_stretch << "\n";
  std::cout << "[rocker-arm] seam " << a << "-" << b << ": cut edges " << plain->cut.cut_edges << " -> " << seamed->cut.cut_edges
            << ", L2 " << plain->metrics.l2_stretch << " -> " << seamed->metrics.l2_stretch << "\n";
}

// Genus 3, R_a a ball around one handle: the cut's loop through that handle must stay (the
// topology needs it, and the project says so), but it leaves the painted faces elsewhere.
TEST(CutControls, CutAvoidsAPaintedHandleWhereTheTopologyAllows) {
  UVBRUSH_LOAD_SHARED(in, "3holes.off");
  Project project(in.mesh);
  const TriMesh& m = project.mesh();
  const Connectivity c(m.F, m.n_vertices());
  RegionSets sets;
  sets.adjust = project.sphere_faces(Eigen::Vector3d(0.25, 0.5, 0.65), 0.16);
  ASSERT_GT(sets.adjust.size(), 100u);
  const auto plain = project.map();
  const int before = cut_edges_touching(m, c, plain->cut.is_cut, project.prepared_faces_of(sets.adjust));
  sets.seams_avoid_adjust = true;
  const auto avoided = project.map(project.seam_options({}, sets));
  const int after = cut_edges_touching(m, c, avoided->cut.is_cut, project.prepared_faces_of(sets.adjust));
  std::cout << "[3holes, ball around one handle] " << sets.adjust.size() << " R_a faces; cut edges touching R_a " << before << " -> "
            << after << " (avoided edges still cut " << avoided->cut.avoided_cut << "), cut " << plain->cut.cut_edges << " -> "
            << avoided->cut.cut_edges << " edges, L2 " << plain->metrics.l2_stretch << " -> " << avoided->metrics.l2_stretch << "\n";
  EXPECT_LT(after, before);
  EXPECT_GT(avoided->cut.avoided_cut, 0);  // the handle's loop
  EXPECT_THAT(project.warnings(), testing::Contains(testing::HasSubstr("the cut still crosses")));
  EXPECT_EQ(avoided->metrics.flipped, 0);
  // Before tightening, the loops that crossed the fewest painted edges wound so that the square map
  // needed 44 inserted vertices (L2 2.44) and the project fell back to loops paying 4x for them;
  // tightened, they stay within 10 % of the unavoided map (measured 1.308 -> 1.284), as the
  // fallback rule asks, whichever of the two the project kept.
  EXPECT_LT(avoided->metrics.l2_stretch, 1.1 * plain->metrics.l2_stretch);
  // The same request again reuses the decision and gives the same map.
  const auto again = project.map(project.seam_options({}, sets));
  EXPECT_EQ(again->metrics.l2_stretch, avoided->metrics.l2_stretch);
  // An avoid_soft given explicitly runs as asked (no fallback).
  ParamOptions soft = project.seam_options({}, sets);
  soft.cut.avoid_soft = 2;
  EXPECT_EQ(project.map(soft)->options.cut.avoid_soft, 2);
  soft.cut.avoid_soft = 0.5;  // would draw the cut onto the avoided faces
  EXPECT_THROW(check_options(soft), InvalidOption);
}

TEST(CutControls, CutAvoidsPaintedCreasesOnFandisk) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  Project project(in.mesh);
  const TriMesh& m = project.mesh();
  const Connectivity c(m.F, m.n_vertices());
  RegionSets sets;
  sets.adjust = project.sharp_faces(30);
  const auto plain = project.map();
  const int before = cut_edges_touching(m, c, plain->cut.is_cut, project.prepared_faces_of(sets.adjust));
  sets.seams_avoid_adjust = true;
  const auto avoided = project.map(project.seam_options({}, sets));
  const int after = cut_edges_touching(m, c, avoided->cut.is_cut, project.prepared_faces_of(sets.adjust));
  std::cout << "[fandisk creases] cut edges touching R_a " << before << " -> " << after << " (avoided edges still cut "
            << avoided->cut.avoided_cut << "), L2 " << plain->metrics.l2_stretch << " -> " << avoided->metrics.l2_stretch << "\n";
  EXPECT_GT(before, 0);
  EXPECT_LT(after, before);
  EXPECT_EQ(avoided->metrics.flipped, 0);
  EXPECT_LT(avoided->metrics.l2_stretch, 1.1 * plain->metrics.l2_stretch);
}

TEST(CutControls, SelectionJsonCarriesTheSeamKeys) {
  const RegionSets s = io::parse_selection_json(R"({"adjust": [1], "seams": [[0, 1]], "no_seam": [3, 4], "seams_avoid_adjust": true})");
  EXPECT_THAT(s.seams, testing::ElementsAre(std::array<int, 2>{0, 1}));
  EXPECT_THAT(s.no_seam, testing::ElementsAre(3, 4));
  EXPECT_TRUE(s.seams_avoid_adjust);
  EXPECT_THROW(io::parse_selection_json(R"({"seams": [[0]]})"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"seams_avoid_adjust": 1})"), IoError);
  const RegionSets back = io::parse_selection_json(io::selection_json(s));
  EXPECT_EQ(back.seams, s.seams);
  EXPECT_EQ(back.no_seam, s.no_seam);
}

TEST(Remesh, StitchedGridUvsPointAtTheirSamples) {
  Project p(generate_cube(8));
  p.map();
  const auto r = p.remesh(MapSlot::Initial, {.grid = 33, .evaluate = false});
  const RemeshResult& g = r->remesh;
  ASSERT_EQ(g.stitched_uv.F_uv.rows(), g.stitched.F.rows());
  for (Eigen::Index f = 0; f < g.stitched.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::RowVector2d uv = g.stitched_uv.uv.row(g.stitched_uv.F_uv(f, k));
      const int i = static_cast<int>(std::lround(uv(0) * 32)), j = static_cast<int>(std::lround(uv(1) * 32));
      ASSERT_EQ(g.image.positions.row(j * 33 + i), g.stitched.V.row(g.stitched.F(f, k)));
    }
}

TEST(Generate, ShapesByName) {
  EXPECT_EQ(generate_shape("cube").n_vertices(), 5402);
  EXPECT_EQ(generate_shape("sphere", 4).n_faces(), 8 * 16);
  EXPECT_GT(generate_shape("torus", 8).n_faces(), 0);
  EXPECT_GT(generate_shape("grid", 3).n_faces(), 0);
  EXPECT_THROW(generate_shape("dodecahedron"), InvalidInput);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TEST(AdjustRatio, FandiskCreasesReachTheAskedRatio) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  Project project(in.mesh);
  project.map();
  RegionSets sets;
  sets.adjust = project.sharp_faces(30);
  // 4 lies past the peak of the ratio the descent's 8 Newton steps reach as the strength rises
  // (3.95 at strength 1.5, 4.16 at 2, 3.58 at 3): the search must turn back, not wander on.
  for (double want : {2.0, 3.0, 4.0}) {
    AssistOptions o;
    o.adjust_ratio = want;
    const auto r = project.assist(sets, o);
    EXPECT_TRUE(r->ratio.met) << want;
    EXPECT_NEAR(r->ratio.achieved / want, 1.0, 0.05) << want;
    EXPECT_EQ(r->metrics.flipped, 0);
    EXPECT_LE(r->ratio.solves, o.ratio_solves);
    std::cout << "[fandisk creases] adjust_ratio " << want << " -> " << r->ratio.achieved << " at strength " << r->ratio.strength
              << " in " << r->ratio.solves << " solves, L2 " << r->metrics.l2_stretch << "\n";
  }
  // the selection's target serves when the options ask none; an unreachable target says so
  sets.adjust_ratio = 2.0;
  EXPECT_NEAR(project.assist(sets)->ratio.achieved / 2.0, 1.0, 0.05);
  AssistOptions hard;
  hard.adjust_ratio = 90;
  hard.ratio_solves = 3;
  const auto r = project.assist(sets, hard);
  EXPECT_FALSE(r->ratio.met);
  EXPECT_THAT(r->warnings, testing::Contains(testing::HasSubstr("not reached")));
  // Beyond the peak (about 4.2): the search turns towards it and reports the largest ratio it found.
  AssistOptions beyond;
  beyond.adjust_ratio = 6;
  beyond.ratio_solves = 6;
  sets.adjust_ratio = 0;
  const auto top = project.assist(sets, beyond);
  EXPECT_FALSE(top->ratio.met);
  EXPECT_GT(top->ratio.achieved, 3.8);  // the 4th solve already passes 3.72, the best of a search that walks on
  EXPECT_EQ(top->metrics.flipped, 0);
  AssistOptions bad;
  bad.adjust_ratio = 0.5;
  EXPECT_THROW(project.assist(sets, bad), InvalidOption);
}

// A target the spring cannot reach on the knight's labels: the search reported 1.128 at strength
// 1e6 with an L2 stretch of 1.4e6 (its ratio still crept up); now no map over 4x the initial L2
// is a candidate, and the warning says why the search stopped. The descent meets it.
TEST(AdjustRatio, UnreachableTargetNeverReturnsADegenerateMap) {
  UVBRUSH_LOAD_SHARED(in, "decimated-knight.off");
  const std::vector<int> labels =
      io::read_vertex_labels(test::shared_mesh_path("decimated-knight-selection.dmat"), in.mesh.n_vertices());
  Project project(in.mesh);
  const auto init = project.map();
  RegionSets sets;
  for (int f = 0; f < in.mesh.n_faces(); ++f) {
    const int l = labels[static_cast<size_t>(in.mesh.F(f, 0))];
    if (l >= 0 && l == labels[static_cast<size_t>(in.mesh.F(f, 1))] && l == labels[static_cast<size_t>(in.mesh.F(f, 2))])
      sets.adjust.push_back(f);
  }
  ASSERT_FALSE(sets.adjust.empty());
  AssistOptions o;
  o.solver = AssistSolver::Spring;
  o.adjust_ratio = 2;
  const auto r = project.assist(sets, o);
  EXPECT_FALSE(r->ratio.met);
  EXPECT_LE(r->metrics.l2_stretch, 4 * init->metrics.l2_stretch);
  EXPECT_EQ(r->metrics.flipped, 0);
  EXPECT_THAT(r->warnings, testing::Contains(testing::HasSubstr("over 4x the initial L2 stretch")));
  // A degenerate start (strength 1e6 gave L2 1.9e5) is left: the search restarts at strength 1.
  o.strength = 1e6;
  const auto from_top = project.assist(sets, o);
  EXPECT_LE(from_top->metrics.l2_stretch, 4 * init->metrics.l2_stretch);
  EXPECT_LT(from_top->ratio.strength, 1e3);
  o.strength = 1;
  o.solver = AssistSolver::Descent;
  const auto d = project.assist(sets, o);
  EXPECT_TRUE(d->ratio.met) << d->ratio.achieved;
}

// Two named groups of fandisk's creases (split at the median centroid x) with their own targets:
// each reaches its ratio, the report names them, and the selection JSON carries them.
TEST(AdjustRatio, NamedGroupsEachReachTheirRatio) {
  UVBRUSH_LOAD_SHARED(in, "fandisk.obj");
  Project project(in.mesh);
  project.map();
  const std::vector<int> sharp = project.sharp_faces(30);
  const TriMesh& m = project.mesh();
  std::vector<double> xs;
  for (int f : sharp) xs.push_back((m.V(m.F(f, 0), 0) + m.V(m.F(f, 1), 0) + m.V(m.F(f, 2), 0)) / 3);
  std::vector<double> sorted = xs;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  RegionSets sets;
  sets.groups = {{"left", {}, 2.0}, {"right", {}, 3.5}};
  for (size_t i = 0; i < sharp.size(); ++i) sets.groups[xs[i] < median ? 0 : 1].faces.push_back(sharp[i]);
  const auto r = project.assist(sets);
  ASSERT_EQ(r->ratio.groups.size(), 2u);  // every R_a face is in a group: no "adjust" entry
  for (const auto& g : r->ratio.groups) {
    EXPECT_TRUE(g.met) << g.name << " " << g.achieved;
    EXPECT_NEAR(g.achieved / g.requested, 1.0, 0.05) << g.name;
    std::cout << "[fandisk groups] " << g.name << " (" << g.faces << " faces): asked " << g.requested << ", got " << g.achieved
              << " at strength " << g.strength << "\n";
  }
  EXPECT_TRUE(r->ratio.met);
  EXPECT_GT(r->ratio.groups[1].strength, r->ratio.groups[0].strength);
  EXPECT_EQ(r->metrics.flipped, 0);
  EXPECT_EQ(r->adjust.faces, static_cast<int>(sharp.size()));
  std::cout << "[fandisk groups] " << r->ratio.solves << " solves, " << r->time_ms << " ms, L2 " << r->metrics.l2_stretch << "\n";
  // The selection JSON round-trips the groups; their faces are R_a ("adjust") faces.
  const RegionSets back = io::parse_selection_json(io::selection_json(sets));
  ASSERT_EQ(back.groups.size(), 2u);
  EXPECT_EQ(back.groups[1].name, "right");
  EXPECT_EQ(back.groups[1].adjust_ratio, 3.5);
  EXPECT_EQ(back.adjust.size(), sharp.size());
  // One face in two groups, a bad ratio, an unknown key: refused with the reason.
  RegionSets twice = sets;
  twice.groups[1].faces.push_back(twice.groups[0].faces[0]);
  EXPECT_THROW(project.assist(twice), InvalidInput);
  RegionSets low = sets;
  low.groups[0].adjust_ratio = 0.5;
  EXPECT_THROW(project.assist(low), InvalidOption);
  EXPECT_THROW(io::parse_selection_json(R"({"groups": [{"name": "a", "faces": [1], "ratio": 2}]})"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"groups": [{"name": "a"}]})"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"groups": [{"name": "a", "faces": [1]}, {"name": "a", "faces": [2]}]})"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"groups": [{"faces": [1]}]})"), IoError);                       // no name
  EXPECT_THROW(io::parse_selection_json(R"({"groups": [{"name": "adjust", "faces": [1]}]})"), InvalidInput);  // reserved
  EXPECT_THROW(io::parse_selection_json("{\"groups\": [{\"name\": \"a\\nb\", \"faces\": [1]}]}"), InvalidInput);
  EXPECT_EQ(io::parse_selection_json(R"({"groups": [{"name": "a", "faces": [1], "adjust_ratio": 0}]})").groups[0].adjust_ratio, 0);
  // An empty group, or one whose faces are all fixed, is refused by name; a bad id names the group.
  RegionSets empty = sets;
  empty.groups.push_back({"none", {}, 2.0});
  EXPECT_THAT([&] { project.assist(empty); }, testing::ThrowsMessage<InvalidInput>(testing::HasSubstr("group 'none' has no R_a faces")));
  RegionSets all_fixed = sets;
  all_fixed.fixed = all_fixed.groups[0].faces;
  EXPECT_THAT([&] { project.assist(all_fixed); }, testing::ThrowsMessage<InvalidInput>(testing::HasSubstr("group 'left' has no R_a faces")));
  RegionSets bad_id = sets;
  bad_id.groups[1].faces.push_back(m.n_faces() + 7);
  EXPECT_THAT([&] { project.assist(bad_id); }, testing::ThrowsMessage<InvalidInput>(testing::HasSubstr("group 'right' face id")));
  // A global target with every R_a face in a group has nothing to apply to: said, and not "met".
  AssistOptions global;
  global.adjust_ratio = 1.5;
  RegionSets no_targets = sets;
  no_targets.groups[0].adjust_ratio = no_targets.groups[1].adjust_ratio = 0;
  const auto g = project.assist(no_targets, global);
  EXPECT_FALSE(g->ratio.met);
  EXPECT_EQ(g->ratio.requested, 0);
  EXPECT_THAT(g->warnings, testing::Contains(testing::HasSubstr("every R_a face is in a group")));
}

}  // namespace
}  // namespace uvbrush
