// Assets in and out: what an OBJ / glTF / PLY carries besides positions survives a map, every
// output format is read back by a reader, stdin/stdout, the version key, unwritable extensions.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/version.h"

namespace uvbrush {
namespace {

using ::testing::HasSubstr;

std::string cli() { return test::cli_path(); }

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Two quads (four triangles) in two objects with materials, groups, smoothing and normals.
const char* kTwoObjects =
    "mtllib scene.mtl\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 3 0 0\nv 4 0 0\nv 4 1 0\nv 3 1 0\n"
    "vn 0 0 1\nvn 0.6 0 0.8\n"
    "o Left\ng front\nusemtl red\ns 1\nf 1//1 2//1 3//2\nf 1//1 3//2 4//1\n"
    "o Right\ng back\nusemtl blue\ns off\nf 5//2 6//2 7//2\nf 5//2 7//2 8//2\n";

TEST(AssetIo, ObjStatementsAndNormalsAreRead) {
  const io::LoadedMesh in = io::parse_obj(kTwoObjects);
  const io::MeshAttributes& at = in.attributes;
  ASSERT_EQ(at.mtllib, std::vector<std::string>{"scene.mtl"});
  ASSERT_EQ(at.normals.rows(), 2);
  ASSERT_EQ(at.F_normal.rows(), 4);
  EXPECT_EQ(at.F_normal(0, 2), 1);
  ASSERT_EQ(at.face_run.size(), 4u);
  const auto& left = at.runs[at.face_run[0]];
  const auto& right = at.runs[at.face_run[3]];
  EXPECT_EQ(left.object, "Left");
  EXPECT_EQ(left.group, "front");
  EXPECT_EQ(left.material, "red");
  EXPECT_EQ(left.smoothing, "1");
  EXPECT_EQ(right.object, "Right");
  EXPECT_EQ(right.material, "blue");
  EXPECT_EQ(right.smoothing, "off");
}

TEST(AssetIo, ParamWritesTheStatementsAndNormalsBack) {
  const std::string dir = test::temp_dir("asset");
  std::ofstream(dir + "/two.obj") << kTwoObjects;
  ASSERT_EQ(test::run(cli() + " param " + dir + "/two.obj -o " + dir + "/map.obj --quiet"), 0);
  const io::LoadedMesh out = io::load_mesh(dir + "/map.obj");
  ASSERT_TRUE(out.uv.has_value());
  const io::MeshAttributes& at = out.attributes;
  EXPECT_EQ(at.mtllib, std::vector<std::string>{"scene.mtl"});
  ASSERT_EQ(at.face_run.size(), 4u);
  EXPECT_EQ(at.runs[at.face_run[0]].object, "Left");
  EXPECT_EQ(at.runs[at.face_run[0]].material, "red");
  EXPECT_EQ(at.runs[at.face_run[3]].object, "Right");
  EXPECT_EQ(at.runs[at.face_run[3]].smoothing, "off");
  ASSERT_EQ(at.F_normal.rows(), 4);
  // each corner keeps its input normal
  const io::LoadedMesh in = io::parse_obj(kTwoObjects);
  for (int f = 0; f < 4; ++f)
    for (int k = 0; k < 3; ++k)
      EXPECT_TRUE(at.normals.row(at.F_normal(f, k)).isApprox(in.attributes.normals.row(in.attributes.F_normal(f, k)))) << f << k;
  // the vertex list is the input's, in order
  EXPECT_TRUE(out.mesh.V.topRows(8) == in.mesh.V);
  // a material library beside the input is still found from a map written in another folder
  std::ofstream(dir + "/scene.mtl") << "newmtl red\nnewmtl blue\n";
  std::filesystem::create_directories(dir + "/sub");
  ASSERT_EQ(test::run(cli() + " param " + dir + "/two.obj -o " + dir + "/sub/map.obj --quiet"), 0);
  EXPECT_EQ(io::load_mesh(dir + "/sub/map.obj").attributes.mtllib, std::vector<std::string>{"../scene.mtl"});
}

TEST(AssetIo, EveryOutputFormatIsReadBackWithItsUvsAndNormals) {
  const std::string dir = test::temp_dir("formats");
  const TriMesh torus = generate_torus(16);
  Project p(torus);
  const auto r = p.map();
  io::MeshAttributes at;  // normals per corner: the vertex direction from the torus axis, per vertex
  at.normals = r->mesh.V.rowwise().normalized();
  at.F_normal = r->mesh.F;
  for (const char* ext : {"obj", "glb", "gltf", "ply"}) {
    const std::string path = dir + "/map." + ext;
    io::write_mesh(path, r->mesh, &r->uv, &at);
    const io::LoadedMesh back = io::load_mesh(path);
    ASSERT_EQ(back.mesh.n_faces(), r->mesh.n_faces()) << ext;
    ASSERT_TRUE(back.uv.has_value()) << ext << ": UVs are read from every format uvbrush writes";
    ASSERT_EQ(back.attributes.F_normal.rows(), r->mesh.n_faces()) << ext << ": normals read back";
    const double tol = std::string(ext) == "glb" || std::string(ext) == "gltf" ? 1e-6 : 1e-12;  // glTF stores float32
    double worst_uv = 0, worst_n = 0, worst_p = 0;
    for (int f = 0; f < r->mesh.n_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        worst_uv = std::max(worst_uv, (back.uv->uv.row(back.uv->F_uv(f, k)) - r->uv.uv.row(r->uv.F_uv(f, k))).norm());
        worst_n = std::max(worst_n, (back.attributes.normals.row(back.attributes.F_normal(f, k)) - at.normals.row(at.F_normal(f, k))).norm());
        worst_p = std::max(worst_p, (back.mesh.V.row(back.mesh.F(f, k)) - r->mesh.V.row(r->mesh.F(f, k))).norm());
      }
    EXPECT_LT(worst_uv, tol) << ext;
    EXPECT_LT(worst_n, 1e-6) << ext;
    EXPECT_LT(worst_p, tol * 10) << ext;
    // the map read back is the same map: metrics through the CLI
    std::string out;
    ASSERT_EQ(test::run(cli() + " metrics " + path + " --json", &out), 0) << ext;
    EXPECT_NEAR(nlohmann::json::parse(out)["L2_stretch"].get<double>(), r->metrics.l2_stretch, 1e-4) << ext;
  }
}

TEST(AssetIo, AnExtensionThatCannotBeWrittenIsAUsageErrorBeforeTheWork) {
  const std::string dir = test::temp_dir("ext");
  ASSERT_EQ(test::run(cli() + " generate torus -o " + dir + "/t.obj 2>/dev/null"), 0);
  for (const char* ext : {"stl", "off", "fbx"}) {
    std::string err;
    EXPECT_EQ(test::run(cli() + " param " + dir + "/t.obj -o " + dir + "/t." + ext + " 2>&1", &err), 2) << ext;
    EXPECT_THAT(err, HasSubstr(std::string("cannot write '.") + ext + "'"));
    EXPECT_FALSE(std::filesystem::exists(dir + "/t." + ext)) << ext;
  }
  EXPECT_THROW(io::write_mesh(dir + "/x.stl", generate_grid(2)), InvalidOption);
}

TEST(AssetIo, StdinAndStdout) {
  const std::string dir = test::temp_dir("stdio");
  ASSERT_EQ(test::run(cli() + " generate torus --n 12 -o " + dir + "/t.obj 2>/dev/null"), 0);
  // OBJ in on stdin, PLY out on stdout
  ASSERT_EQ(test::run("cat " + dir + "/t.obj | " + cli() + " param - --format obj -o - --output-format ply --quiet > " + dir + "/m.ply"), 0);
  const io::LoadedMesh ply = io::load_mesh(dir + "/m.ply");
  EXPECT_TRUE(ply.uv.has_value());
  const std::string file_out = dir + "/f.obj";
  ASSERT_EQ(test::run(cli() + " param " + dir + "/t.obj -o " + file_out + " --quiet"), 0);
  std::string piped;
  ASSERT_EQ(test::run("cat " + dir + "/t.obj | " + cli() + " param - --format obj -o - -q", &piped), 0);
  EXPECT_EQ(piped, slurp(file_out)) << "stdout carries exactly the file's bytes";
  // the summary goes to stderr when the mesh is on stdout
  std::string err;
  ASSERT_EQ(test::run(cli() + " param " + dir + "/t.obj -o - 2>&1 >/dev/null", &err), 0);
  EXPECT_THAT(err, HasSubstr("L2 stretch"));
  // refusals
  EXPECT_EQ(test::run("cat " + dir + "/t.obj | " + cli() + " param - -o " + dir + "/x.obj 2>&1", &err), 2);
  EXPECT_THAT(err, HasSubstr("needs --format"));
  EXPECT_EQ(test::run(cli() + " param " + dir + "/t.obj -o - --json 2>&1", &err), 2);
  EXPECT_THAT(err, HasSubstr("--json cannot go there too"));
  EXPECT_EQ(test::run("printf 'v 0 0 0\\n' | " + cli() + " info - --format obj 2>&1", &err), 4);
  EXPECT_THAT(err, HasSubstr("no faces"));
}

TEST(AssetIo, EveryJsonCarriesTheVersionAndNullForWhatDoesNotApply) {
  const std::string dir = test::temp_dir("version");
  ASSERT_EQ(test::run(cli() + " generate cube --n 4 -o " + dir + "/c.obj 2>/dev/null"), 0);
  std::string out;
  ASSERT_EQ(test::run(cli() + " param " + dir + "/c.obj -o " + dir + "/m.obj --json", &out), 0);
  auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["uvbrush_version"], version());
  ASSERT_TRUE(j.contains("charts"));
  EXPECT_TRUE(j["charts"].is_null());  // one part: no atlas
  EXPECT_TRUE(j["packing_efficiency"].is_null());
  EXPECT_EQ(j["parts"], 1);
  EXPECT_TRUE(j["repairs"].is_array());
  EXPECT_EQ(j["vertex_list"]["input"], 98);
  for (const std::string& cmd : {" info " + dir + "/c.obj --json", " metrics " + dir + "/m.obj --json",
                                " remesh " + dir + "/m.obj -o " + dir + "/r.obj --grid 17 --json",
                                " cut " + dir + "/c.obj -o " + dir + "/cut.obj --json"}) {
    ASSERT_EQ(test::run(cli() + cmd, &out), 0) << cmd;
    EXPECT_EQ(nlohmann::json::parse(out)["uvbrush_version"], version()) << cmd;
  }
}

TEST(AssetIo, TheVertexListSurvivesAWeld) {
  // a quad whose diagonal was split by an exporter (a seam): 6 v lines, 4 distinct positions
  const std::string dir = test::temp_dir("weld");
  std::ofstream(dir + "/w.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 4 6 5\n";
  ASSERT_EQ(test::run(cli() + " param " + dir + "/w.obj -o " + dir + "/m.obj -q"), 0);
  const std::string text = slurp(dir + "/m.obj");
  std::istringstream lines(text);
  int v = 0;
  for (std::string line; std::getline(lines, line);) v += line.rfind("v ", 0) == 0;
  EXPECT_EQ(v, 6) << text;
  const io::LoadedMesh in = io::load_mesh(dir + "/w.obj"), out = io::load_mesh(dir + "/m.obj");
  EXPECT_TRUE(out.mesh.V.topRows(6) == in.mesh.V);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

int count_lines(const std::string& text, const std::string& prefix) {
  std::istringstream lines(text);
  int n = 0;
  for (std::string line; std::getline(lines, line);) n += line.rfind(prefix, 0) == 0;
  return n;
}

TEST(AssetIo, MapsInEveryFormatAreTakenBackByInit) {
  const std::string dir = test::temp_dir("init");
  ASSERT_EQ(test::run(cli() + " generate cube --n 6 -o " + dir + "/c.obj 2>/dev/null"), 0);
  for (const char* ext : {"obj", "glb", "gltf", "ply"}) {
    const std::string map = dir + "/m." + ext;
    ASSERT_EQ(test::run(cli() + " param " + dir + "/c.obj -o " + map + " -q"), 0) << ext;
    std::string err;
    EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --init " + map + " --adjust-sharp 30 -o " + dir + "/a_" + ext +
                            ".obj -q 2>&1",
                        &err),
              0)
        << ext << ": " << err;
    EXPECT_EQ(test::run(cli() + " remesh " + map + " --grid 33 -o " + dir + "/r_" + ext + ".obj -q 2>&1", &err), 0) << ext << ": " << err;
  }
}

TEST(AssetIo, AnObjWrittenRunByRunWithInsertedVerticesIsTakenBack) {
  // a genus-2 slab whose square map splits chords, with two materials: the faces are written run
  // by run (inserted ones with their material), and --init matches them back whatever the order
  const std::string dir = test::temp_dir("runs");
  ASSERT_EQ(test::run(cli() + " generate holes --genus 2 --n 2 -o " + dir + "/h.obj 2>/dev/null"), 0);
  const std::string text = slurp(dir + "/h.obj");
  std::string out;
  std::istringstream lines(text);
  int f = 0;
  const int nf = count_lines(text, "f ");
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("f ", 0) == 0) {
      if (f == 0) out += "usemtl A\n";
      if (f == nf / 2) out += "usemtl B\n";
      ++f;
    }
    out += line + "\n";
  }
  std::ofstream(dir + "/hm.obj") << out;
  std::string j;
  ASSERT_EQ(test::run(cli() + " param " + dir + "/hm.obj -o " + dir + "/map.obj --json 2>/dev/null", &j), 0);
  const int inserted = nlohmann::json::parse(j)["inserted_vertices"].get<int>();
  EXPECT_GT(inserted, 0) << "the test needs a map with inserted vertices";
  EXPECT_EQ(count_lines(slurp(dir + "/map.obj"), "usemtl "), 2);
  std::string err;
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/hm.obj --init " + dir + "/map.obj --adjust-sphere 0,0,0,0.5 -o " + dir +
                          "/a.obj -q 2>&1",
                      &err),
            0)
      << err;
}

TEST(AssetIo, RepairedMeshesSurviveAReadBack) {
  // a book of three pages (one edge, three faces): split apart, written, read back as three
  // sheets (the weld joins only pairs of open edges), and remeshed from the map file
  const std::string dir = test::temp_dir("book");
  std::ofstream(dir + "/book.obj") << "v 0 0 0\nv 0 0 1\nv 1 0 0\nv 0 1 0\nv -1 -1 0\nv 1 1 0\nv 2 0 0\n"
                                      "f 1 2 3\nf 3 2 7\nf 2 1 4\nf 4 1 6\nf 1 2 5\n";
  ASSERT_EQ(test::run(cli() + " param " + dir + "/book.obj -o " + dir + "/m.obj -q"), 0);
  std::string info;
  ASSERT_EQ(test::run(cli() + " info " + dir + "/m.obj --json", &info), 0);
  EXPECT_TRUE(nlohmann::json::parse(info)["manifold"].get<bool>()) << info;
  std::string err;
  EXPECT_EQ(test::run(cli() + " remesh " + dir + "/m.obj --grid 17 -o " + dir + "/r.obj -q 2>&1", &err), 0) << err;
  // duplicates with the drop switched off are refused
  std::ofstream(dir + "/dup.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\nf 2 4 3\n";
  EXPECT_EQ(test::run(cli() + " --no-drop-degenerate param " + dir + "/dup.obj -o " + dir + "/d.obj 2>&1", &err), 3);
  EXPECT_THAT(err, HasSubstr("repeats the vertices of face"));
}

TEST(AssetIo, OrientationFollowsTheMajorityOfEachPart) {
  // a sphere with a third of its faces reversed, the first among them: the repair flips the third
  TriMesh s = generate_sphere(4);
  const int third = s.n_faces() / 3;
  for (int f = 0; f < third; ++f) std::swap(s.F(f, 1), s.F(f, 2));
  const RepairResult r = prepare_mesh(s);
  ASSERT_FALSE(r.records.empty());
  EXPECT_EQ(r.records.back().kind, "orientation");
  EXPECT_EQ(r.records.back().count, third);
  double volume = 0;  // signed volume: positive for outward faces
  for (int f = 0; f < r.mesh.n_faces(); ++f)
    volume += r.mesh.V.row(r.mesh.F(f, 0)).dot(r.mesh.V.row(r.mesh.F(f, 1)).cross(r.mesh.V.row(r.mesh.F(f, 2)))) / 6;
  EXPECT_GT(volume, 0);
  EXPECT_THROW(prepare_mesh(s, {.reorient = false}), InvalidInput);
}

TEST(AssetIo, AnAtlasWithALoneTriangleRemeshesTheRest) {
  const std::string dir = test::temp_dir("lone");
  TriMesh cube = generate_cube(4);
  TriMesh m;
  m.V.resize(cube.n_vertices() + 3, 3);
  m.V << cube.V, Eigen::RowVector3d(5, 0, 0), Eigen::RowVector3d(6, 0, 0), Eigen::RowVector3d(5, 1, 0);
  m.F.resize(cube.n_faces() + 1, 3);
  m.F << cube.F, Eigen::RowVector3i(cube.n_vertices(), cube.n_vertices() + 1, cube.n_vertices() + 2);
  io::write_obj(dir + "/m.obj", m);
  ASSERT_EQ(test::run(cli() + " param " + dir + "/m.obj -o " + dir + "/map.obj -q 2>/dev/null"), 0);
  std::string out;
  ASSERT_EQ(test::run(cli() + " remesh " + dir + "/map.obj --grid 17 -o " + dir + "/r.obj --json 2>/dev/null", &out), 0);
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["components"], 2);
  EXPECT_TRUE(j["manifold"].get<bool>());
  EXPECT_THAT(j["warnings"].dump(), HasSubstr("kept as they are"));
}

}  // namespace
}  // namespace uvbrush
