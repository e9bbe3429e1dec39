#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "test_meshes.h"
#include "uvbrush/io/mesh_io.h"

namespace uvbrush {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::string cli() { return test::cli_path(); }

TEST(Cli, InfoJsonHasTheContractKeys) {
  const std::string p = test::shared_mesh_path("fandisk.obj");
  if (p.empty()) {
    if (test::under_ci()) FAIL() << "shared meshes missing under CI";
    GTEST_SKIP() << "*** SKIPPED: ../shared/meshes absent ***";
  }
  std::string out;
  ASSERT_EQ(test::run(cli() + " info " + p + " --json", &out), 0);
  const auto j = nlohmann::json::parse(out);
  for (const char* k : {"vertices", "faces", "components", "boundary_loops", "genus", "manifold", "bbox_diagonal", "problems"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["vertices"], 6475);
  EXPECT_EQ(j["genus"], 0);
  EXPECT_EQ(j["manifold"], true);
  const std::string truck = test::shared_mesh_path("truck.obj");
  ASSERT_EQ(test::run(cli() + " info " + truck + " --json", &out), 0);
  EXPECT_EQ(nlohmann::json::parse(out)["manifold"], false);
}

TEST(Cli, UnreadableFileExitsNonZeroWithOneLine) {
  const std::string dir = test::temp_dir("cli");
  std::ofstream(dir + "/bad.off") << "OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n";
  std::string err;
  const int code = test::run(cli() + " info " + dir + "/bad.off 2>&1 >/dev/null", &err);
  EXPECT_EQ(code, 4);
  EXPECT_THAT(err, HasSubstr("NaN"));
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1);
  EXPECT_EQ(test::run(cli() + " info --bogus-flag x 2>/dev/null"), 2);
  EXPECT_EQ(test::run(cli() + " generate cube --n 0 -o " + dir + "/c.obj 2>/dev/null"), 2);
  // A first word that is no command is named, with the commands there are.
  EXPECT_EQ(test::run(cli() + " parm " + dir + "/bad.off 2>&1 >/dev/null", &err), 2);
  EXPECT_THAT(err, HasSubstr("unknown command 'parm'"));
  EXPECT_THAT(err, HasSubstr("param, assist"));
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1);
  // A range's whole-number bounds in full.
  ASSERT_EQ(test::run(cli() + " generate cube --n 3 -o " + dir + "/c.obj 2>/dev/null"), 0);
  EXPECT_EQ(test::run(cli() + " param " + dir + "/c.obj --grid 1 -o " + dir + "/p.obj 2>&1 >/dev/null", &err), 2);
  EXPECT_THAT(err, HasSubstr("grid: 1 is outside [2, 4194305]"));
  // assist on a two-part mesh says so, whether or not the selection finds faces.
  {
    std::ofstream two(dir + "/two.obj");
    two << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 1 2 3\nf 4 5 6\n";
  }
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/two.obj --adjust-sharp 30 -o " + dir + "/a2.obj 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("the mesh has 2 parts"));
}

TEST(Cli, ServeStaysOnLoopbackUnlessToldOtherwise) {
  std::string err;
  EXPECT_EQ(test::run(cli() + " serve --host 0.0.0.0 --port 0 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("needs --allow-remote"));
  EXPECT_EQ(test::run(cli() + " serve --host \"127.0.0.1'; true '\" --port 0 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("not an address or host name"));
  EXPECT_EQ(test::run(cli() + " serve --port 0 --web-dir /nonexistent-uvbrush 2>&1 >/dev/null", &err), 4);
  EXPECT_THAT(err, HasSubstr("front-end folder does not exist"));
}

TEST(Cli, GenerateThenParamKeepsTheVertexList) {
  const std::string dir = test::temp_dir("cli");
  ASSERT_EQ(test::run(cli() + " generate grid --n 10 -o " + dir + "/g.obj 2>/dev/null"), 0);
  std::string out;
  ASSERT_EQ(test::run(cli() + " param " + dir + "/g.obj -o " + dir + "/p.obj --json", &out), 0);
  const auto j = nlohmann::json::parse(out);
  for (const char* k : {"L2_stretch", "Linf_stretch", "flipped", "method", "domain", "iterations", "time_ms"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_NEAR(j["L2_stretch"].get<double>(), 1.0, 1e-9);
  const io::LoadedMesh a = io::load_mesh(dir + "/g.obj"), b = io::load_mesh(dir + "/p.obj");
  EXPECT_TRUE(a.mesh.V == b.mesh.V);
  ASSERT_TRUE(b.uv.has_value());
  std::string metrics;
  ASSERT_EQ(test::run(cli() + " metrics " + dir + "/p.obj --json", &metrics), 0);
  EXPECT_NEAR(nlohmann::json::parse(metrics)["L2_stretch"].get<double>(), j["L2_stretch"].get<double>(), 1e-12);
  // A mesh with several components gets one chart per part, packed into the unit square.
  std::ofstream(dir + "/two.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 1 2 3\nf 4 5 6\n";
  std::string two;
  ASSERT_EQ(test::run(cli() + " param " + dir + "/two.obj -o " + dir + "/tp.obj --json 2>/dev/null", &two), 0);
  const auto tj = nlohmann::json::parse(two);
  EXPECT_EQ(tj["parts"], 2);
  ASSERT_EQ(tj["charts"].size(), 2u);
  EXPECT_EQ(tj["flipped"], 0);
  const io::LoadedMesh tp = io::load_mesh(dir + "/tp.obj");
  ASSERT_TRUE(tp.uv.has_value());
  EXPECT_GE(tp.uv->uv.minCoeff(), 0.0);
  EXPECT_LE(tp.uv->uv.maxCoeff(), 1.0);
  const auto box = [&](int c, int k) { return tj["charts"][c]["uv_box"][k].get<double>(); };
  EXPECT_TRUE(box(0, 2) <= box(1, 0) || box(1, 2) <= box(0, 0) || box(0, 3) <= box(1, 1) || box(1, 3) <= box(0, 1));
}

// `param` with its defaults, then `remesh` at any size: re-quantised, watertight, the input genus.
TEST(Cli, ParamDefaultsThenRemeshAtAnyGrid) {
  const std::string dir = test::temp_dir("requant");
  ASSERT_EQ(test::run(cli() + " generate torus --n 20 -o " + dir + "/t.obj 2>/dev/null"), 0);
  ASSERT_EQ(test::run(cli() + " param " + dir + "/t.obj -o " + dir + "/m.obj 2>/dev/null"), 0);
  for (int n : {23, 64, 257}) {
    std::string out;
    ASSERT_EQ(test::run(cli() + " remesh " + dir + "/m.obj --grid " + std::to_string(n) + " -o " + dir + "/r.obj --json", &out), 0) << n;
    const auto j = nlohmann::json::parse(out);
    EXPECT_EQ(j["genus"], 1) << n;
    EXPECT_EQ(j["boundary_loops"], 0) << n;
    EXPECT_TRUE(j["manifold"].get<bool>()) << n;
    EXPECT_EQ(j["requantized"].get<bool>(), n != 257) << n;
    EXPECT_EQ(j["max_uv_displacement"].get<double>() > 0, n != 257) << n;
  }
  // The CLI adds its own flag to a core hint; a bad flag value is a usage error (2).
  std::ofstream(dir + "/tri.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  std::string err;
  EXPECT_EQ(test::run(cli() + " param " + dir + "/tri.obj -o " + dir + "/x.obj 2>&1", &err), 3);
  EXPECT_THAT(err, HasSubstr("--domain circle"));
  // The one closed mesh without a seed cut: every vertex of valence 3. Refused, saying what to do.
  std::ofstream(dir + "/tet.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  EXPECT_EQ(test::run(cli() + " param " + dir + "/tet.obj -o " + dir + "/x.obj 2>&1", &err), 3);
  EXPECT_THAT(err, HasSubstr("tetrahedron): subdivide it first"));
  EXPECT_EQ(test::run(cli() + " param " + dir + "/t.obj -o " + dir + "/x.obj --eta 7 2>/dev/null"), 2);
  EXPECT_EQ(test::run(cli() + " param " + dir + "/t.obj -o " + dir + "/x.obj --domain disc 2>/dev/null"), 2);
  // An output that is the input (also through a link) is refused unless --force (issue 19 item 7).
  {
    const std::string before = [&] { std::ifstream f(dir + "/t.obj"); return std::string((std::istreambuf_iterator<char>(f)), {}); }();
    EXPECT_EQ(test::run(cli() + " cut " + dir + "/t.obj -o " + dir + "/t.obj 2>&1", &err), 4);
    EXPECT_THAT(err, HasSubstr("refusing to overwrite"));
    std::filesystem::create_symlink(dir + "/t.obj", dir + "/link.obj");
    EXPECT_EQ(test::run(cli() + " param " + dir + "/link.obj -o " + dir + "/t.obj 2>/dev/null"), 4);
    const std::string after = [&] { std::ifstream f(dir + "/t.obj"); return std::string((std::istreambuf_iterator<char>(f)), {}); }();
    EXPECT_EQ(before, after);
  }
  // --image by its extension: a real OpenEXR pair for .exr (magic 76 2f 31 01), the PNG set for
  // .png, and any other extension refused before the remesh runs (it once wrote a PNG as .exr).
  {
    ASSERT_EQ(test::run(cli() + " remesh " + dir + "/m.obj --grid 33 -o " + dir + "/r.obj --image " + dir + "/gi.exr 2>/dev/null"), 0);
    for (const char* f : {"/gi.exr", "/gi.normals.exr"}) {
      std::ifstream in(dir + f, std::ios::binary);
      char magic[4] = {};
      in.read(magic, 4);
      EXPECT_EQ(std::string(magic, 4), std::string("\x76\x2f\x31\x01", 4)) << f;
    }
    ASSERT_EQ(test::run(cli() + " remesh " + dir + "/m.obj --grid 33 -o " + dir + "/r.obj --image " + dir + "/gi.PNG 2>/dev/null"), 0);
    std::ifstream png(dir + "/gi.PNG", std::ios::binary);
    char sig[4] = {};
    png.read(sig, 4);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG");
    EXPECT_TRUE(std::filesystem::exists(dir + "/gi.PNG.json"));
    std::filesystem::remove(dir + "/r2.obj");
    EXPECT_EQ(test::run(cli() + " remesh " + dir + "/m.obj --grid 33 -o " + dir + "/r2.obj --image " + dir + "/gi.jpg 2>&1", &err), 2);
    EXPECT_THAT(err, HasSubstr("cannot write a geometry image as '.jpg'"));
    EXPECT_FALSE(std::filesystem::exists(dir + "/r2.obj")) << "refused before any output";
  }
  // --solver on param is the deprecated spelling of --lu: it still works, with a warning.
  EXPECT_EQ(test::run(cli() + " param " + dir + "/t.obj -o " + dir + "/x.obj --solver klu 2>&1", &err), 0);
  EXPECT_THAT(err, HasSubstr("deprecated"));
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TEST(Cli, InterruptedRunLeavesNoPartialFile) {
  const std::string dir = test::temp_dir("kill");
  std::string out;
  // SIGTERM a demo mid-way: exit 143, no temporary file left, every written OBJ complete. Grid 257 makes the demo
  // about 6.5 s here, so the signal lands before its end on a machine several times faster.
  const int code = test::run("timeout --preserve-status -s TERM 1.5 " + cli() + " demo --grids 65,129,257 --out " + dir +
                             "/d > /dev/null 2>&1; echo $?", &out);
  ASSERT_EQ(code, 0);
  EXPECT_EQ(std::stoi(out), 143);
  for (const auto& e : std::filesystem::directory_iterator(dir + "/d")) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.find(".tmp."), std::string::npos) << name;
    if (e.path().extension() == ".obj") {
      EXPECT_NO_THROW(io::load_mesh(e.path().string())) << name;
    }
  }
}


TEST(Cli, BadOutputsScalesAndIdsGetTheirOwnMessages) {
  // Issue 19 item 10.
  const std::string dir = test::temp_dir("cli10");
  ASSERT_EQ(test::run(cli() + " generate cube --n 3 -o " + dir + "/c.obj 2>/dev/null"), 0);
  std::ofstream(dir + "/file") << "mine";
  std::string err;
  // `run --out FILE`: exit 4 naming it (was exit 5 from a filesystem exception).
  EXPECT_EQ(test::run(cli() + " run " + dir + "/c.obj --out " + dir + "/file 2>&1 >/dev/null", &err), 4);
  EXPECT_THAT(err, HasSubstr("--out exists and is not a folder"));
  // A bad input creates no --out folder.
  EXPECT_EQ(test::run(cli() + " run " + dir + "/absent.obj --out " + dir + "/made 2>&1 >/dev/null", &err), 4);
  EXPECT_FALSE(std::filesystem::exists(dir + "/made"));
  // A size below the cut's minimum is refused after the initial map, before the assisted maps, and
  // the hint names run's own flag (--grids, not --grid).
  EXPECT_EQ(test::run(cli() + " run " + dir + "/c.obj --adjust-sharp 30 --grids 2,17 --no-pictures --out " + dir + "/g 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("too coarse"));
  EXPECT_THAT(err, HasSubstr("--grids"));
  EXPECT_THAT(err, testing::Not(HasSubstr("assisted")));
  EXPECT_EQ(test::run(cli() + " run " + dir + "/c.obj --grid 2 --no-pictures --out " + dir + "/g2 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("(use a larger --grid)"));  // the initial map's boundary: --grid, even in run
  {
    std::ifstream meminfo("/proc/meminfo");
    std::string key, unit;
    double kb = 0, available = 0;
    while (meminfo >> key >> kb >> unit)
      if (key == "MemAvailable:") available = kb * 1024;
    if (available > 0 && available < 80e9) {  // 8193^2 samples need ~87 GB: refused here, never started
      EXPECT_EQ(test::run(cli() + " run " + dir + "/c.obj --grids 17,8193 --no-pictures --out " + dir + "/g3 2>&1 >/dev/null", &err), 3);
      EXPECT_THAT(err, HasSubstr("GB of memory"));  // before any remesh: refused after the initial map
      EXPECT_THAT(err, testing::Not(HasSubstr("remesh 17")));
    }
  }
  // A core option out of range names the CLI flag that sets it.
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --adjust-sharp 30 --adjust-ratio 0.5 -o " + dir + "/a.obj 2>&1", &err), 2);
  EXPECT_THAT(err, HasSubstr("(flag --adjust-ratio)"));
  // Coordinates of 1e+150 are not "zero-area faces".
  const TriMesh cube = io::load_mesh(dir + "/c.obj").mesh;
  for (double scale : {1e150, 1e-150}) {
    TriMesh m = cube;
    m.V *= scale;
    io::write_obj(dir + "/s.obj", m);
    EXPECT_EQ(test::run(cli() + " param " + dir + "/s.obj -o " + dir + "/o.obj 2>&1 >/dev/null", &err), 3);
    EXPECT_THAT(err, HasSubstr("units across"));
    EXPECT_THAT(err, Not(HasSubstr("zero-area")));
  }
  // A nan angle is not "no selector" (it read as unset: "selection is empty"), nor is a nan limit no limit.
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --adjust-sharp nan -o " + dir + "/a.obj 2>&1 >/dev/null", &err), 2);
  EXPECT_THAT(err, HasSubstr("--adjust-sharp: Value nan not in range 0 to 180"));
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --adjust-sharp 30deg -o " + dir + "/a.obj 2>&1 >/dev/null", &err), 2);
  EXPECT_THAT(err, HasSubstr("not a number: 30deg"));
  EXPECT_EQ(test::run(cli() + " serve --job-time-limit nan 2>&1 >/dev/null", &err), 2);
  EXPECT_THAT(err, HasSubstr("--job-time-limit: Value nan"));
  // A label in both lists is refused (its faces went to R_f without a word).
  {
    std::ofstream dmat(dir + "/l.dmat");
    dmat << "1 " << cube.n_vertices() << "\n";
    for (int v = 0; v < cube.n_vertices(); ++v) dmat << (v % 3) << "\n";
  }
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --labels " + dir + "/l.dmat --adjust-labels 1,2 --fixed-labels 2 -o " + dir +
                          "/a.obj 2>&1 >/dev/null",
                      &err),
            2);
  EXPECT_THAT(err, HasSubstr("label 2 is in both --adjust-labels and --fixed-labels"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/a.obj"));
  // Selectors that match nothing are told apart from no selector; label lists need their file.
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --adjust-sphere 100,100,100,1 -o " + dir + "/a.obj 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("the regions given match no face"));
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --fixed-labels 2 -o " + dir + "/a.obj 2>&1 >/dev/null", &err), 2);
  EXPECT_THAT(err, HasSubstr("--fixed-labels needs --labels FILE"));
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --labels " + dir + "/l.dmat --fixed-labels 7 -o " + dir + "/a.obj 2>&1 >/dev/null", &err), 2);
  EXPECT_THAT(err, HasSubstr("label 7 (--fixed-labels) is on no vertex"));
  // A map written as GLB is read back (TEXCOORD_0) and remeshed; a format without UVs says so.
  ASSERT_EQ(test::run(cli() + " assist " + dir + "/c.obj --adjust-sharp 30 -o " + dir + "/m.glb 2>/dev/null >/dev/null"), 0);
  EXPECT_EQ(test::run(cli() + " remesh " + dir + "/m.glb --grid 33 -o " + dir + "/r.obj 2>&1 >/dev/null", &err), 0) << err;
  EXPECT_TRUE(std::filesystem::exists(dir + "/r.obj"));
  EXPECT_EQ(test::run(cli() + " remesh " + dir + "/c.obj --grid 33 -o " + dir + "/r2.obj 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("has no UV coordinates"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/a.obj"));
  // `run` takes a ratio target and its report keeps assist's (options, adjust_ratio, warnings).
  std::string out;
  ASSERT_EQ(test::run(cli() + " run " + dir + "/c.obj --adjust-sharp 30 --adjust-ratio 1.5 --solver spring --grids 17 --no-pictures --out " +
                          dir + "/run --json 2>/dev/null",
                      &out),
            0);
  const nlohmann::json run_report = nlohmann::json::parse(out);
  const nlohmann::json& spring = run_report["maps"]["spring"];
  EXPECT_EQ(spring["options"]["adjust_ratio"], 1.5);
  EXPECT_EQ(spring["adjust_ratio"]["requested"], 1.5);
  EXPECT_TRUE(spring.contains("density_ratio") && spring.contains("warnings"));
  // A face id of 2^64 - 1 is reported as itself, not as -1.
  std::ofstream(dir + "/sel.json") << R"({"adjust": [18446744073709551615]})";
  EXPECT_EQ(test::run(cli() + " assist " + dir + "/c.obj --selection " + dir + "/sel.json -o " + dir + "/a.obj 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("18446744073709551615"));
  // A device is named whatever its extension, a byte-order mark is stripped from OFF too, and an
  // output that is not a regular file is refused before the work.
  EXPECT_EQ(test::run(cli() + " info /dev/zero 2>&1 >/dev/null", &err), 4);
  EXPECT_THAT(err, HasSubstr("a device"));
  std::ofstream(dir + "/bom.off") << "\xEF\xBB\xBFOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(test::run(cli() + " info " + dir + "/bom.off > /dev/null 2>&1"), 0);
  EXPECT_EQ(test::run(cli() + " param " + dir + "/c.obj -o /dev/null 2>&1 >/dev/null", &err), 4);
  EXPECT_THAT(err, HasSubstr("not a regular file"));
  EXPECT_THAT(err, Not(HasSubstr("parameterize done")));
  // --host is parsed as an address: "127.evil.example" is a name, not loopback.
  EXPECT_EQ(test::run(cli() + " serve --host 127.evil.example --port 0 2>&1 >/dev/null", &err), 3);
  EXPECT_THAT(err, HasSubstr("needs --allow-remote"));
}

}  // namespace
}  // namespace uvbrush
