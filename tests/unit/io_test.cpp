#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <csignal>
#include <chrono>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <cstring>
#include <random>

#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/remesh/geometry_image.h"

namespace uvbrush {
namespace {

using ::testing::HasSubstr;

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string load_error(const std::string& path) {
  try {
    io::load_mesh(path);
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

TEST(BadInput, EachFileGivesItsClearError) {
  const std::string dir = test::temp_dir("bad");
  struct Case {
    std::string name, bytes, expect;
  };
  std::string binary_ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  binary_ply += std::string(12, '\0');  // truncated: 1 of 3 vertices, no face
  std::mt19937 rng(7);
  std::string noise(4000, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xff);
  const std::vector<Case> cases = {
      {"empty.obj", "", "file is empty"},
      {"truncated.ply", binary_ply, "truncated"},
      {"nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"},
      {"index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "out of range"},
      {"index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "out of range"},
      {"two.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "face with 2 vertices"},
      {"noise.stl", noise, "not an STL file, or a truncated one"},
      {"nofaces.obj", "v 0 0 0\nv 1 0 0\n", "no faces"},
      {"garbage.off", "OFF\n3 1 0\n0 0 zero\n1 0 0\n0 1 0\n3 0 1 2\n", "expected vertex coordinate"},
      {"huge.off", "OFF\n2000000000 2000000000 0\n0 0 0\n", "truncated"},
      {"mesh.xyz", "v 0 0 0\n", "unknown mesh format"},
  };
  for (const Case& c : cases) {
    const std::string path = dir + "/" + c.name;
    write_bytes(path, c.bytes);
    const std::string err = load_error(path);
    EXPECT_THAT(err, HasSubstr(c.expect)) << c.name;
    EXPECT_EQ(err.find('\n'), std::string::npos) << "one line: " << c.name;
  }
  EXPECT_THAT(load_error(dir + "/missing.obj"), HasSubstr("file not found"));
}

TEST(Io, ObjRoundTripIsExact) {
  const std::string dir = test::temp_dir("obj");
  TriMesh m = generate_sphere(3);
  UvMap uv;
  uv.uv = m.V.leftCols(2) * (1.0 / 3.0);
  uv.F_uv = m.F;
  io::write_obj(dir + "/a.obj", m, &uv);
  const io::LoadedMesh back = io::load_mesh(dir + "/a.obj");
  ASSERT_TRUE(back.uv.has_value());
  EXPECT_TRUE(back.mesh.V == m.V);  // bitwise: shortest round-trip formatting
  EXPECT_TRUE(back.mesh.F == m.F);
  EXPECT_TRUE(back.uv->uv == uv.uv);
  // No temporary files left next to the output.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(Io, SeamSplitObjIsWeldedIntoOneSurface) {
  // Two triangles sharing an edge whose vertices were duplicated by a UV seam.
  const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 4 6 5\n";
  const io::LoadedMesh m = io::parse_obj(text);
  EXPECT_EQ(m.welded_vertices, 2);
  EXPECT_EQ(m.mesh.n_vertices(), 6);  // the file's vertex list is kept; the welded rows are unreferenced
  EXPECT_EQ(validate(m.mesh).referenced_vertices, 4);
  EXPECT_EQ(m.mesh.F(1, 0), 1);
  EXPECT_EQ(m.mesh.F(1, 2), 2);
}

TEST(Io, PointTouchingVerticesAreNotWelded) {
  // Two triangles meeting at one point (a bow-tie if welded): kept apart.
  const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nv -1 0 0\nv 0 -1 0\nf 1 2 3\nf 4 5 6\n";
  EXPECT_EQ(io::parse_obj(text).welded_vertices, 0);
}

TEST(Io, PolygonsAreTriangulatedAndNegativeIndicesResolve) {
  const io::LoadedMesh m = io::parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n");
  EXPECT_EQ(m.mesh.n_faces(), 2);
  EXPECT_EQ(m.polygons_split, 1);
  const io::LoadedMesh off = io::parse_off("OFF\n# comment\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  EXPECT_EQ(off.mesh.n_faces(), 2);
}

TEST(Io, AssimpFormatsLoad) {
  const std::string dir = test::temp_dir("assimp");
  // ASCII STL of one quad as two facets: welded back to 4 vertices.
  write_bytes(dir + "/q.stl",
              "solid q\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\nendfacet\n"
              "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid q\n");
  const io::LoadedMesh stl = io::load_mesh(dir + "/q.stl");
  EXPECT_EQ(stl.mesh.n_faces(), 2);
  EXPECT_EQ(stl.mesh.n_vertices(), 4);
  const TriMesh cube = generate_cube(2);
  const Eigen::MatrixX3i colors = Eigen::MatrixX3i::Constant(cube.n_faces(), 3, 200);
  io::write_ply_face_colors(dir + "/c.ply", cube, colors);
  const io::LoadedMesh ply = io::load_mesh(dir + "/c.ply");
  EXPECT_EQ(ply.mesh.n_faces(), cube.n_faces());
  EXPECT_EQ(ply.mesh.n_vertices(), cube.n_vertices());
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

// Inputs found by tools/fuzz.sh; each crashed or hit undefined behaviour before its fix.
TEST(FuzzRegressions, HugeNumberInSelectionIsMalformedJson) {
  EXPECT_THROW(io::parse_selection_json("6e6666ss"), IoError);
  EXPECT_THROW(io::parse_selection_json(R"({"adjust": [1e400]})"), IoError);
}

TEST(FuzzRegressions, HugeDmatLabelIsAnError) {
  const std::string dir = test::temp_dir("fuzz");
  std::ofstream(dir + "/l.dmat") << "1 2\n4100190000\n0\n";
  EXPECT_THROW(io::read_vertex_labels(dir + "/l.dmat", 2), IoError);
}

TEST(FuzzRegressions, UvOutsideTheSquareIsRefusedByRemesh) {
  const io::LoadedMesh m = io::parse_obj(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 26666666666.6\nf 1/1 2/2 3/3\n");
  ASSERT_TRUE(m.uv.has_value());
  EXPECT_THROW(remesh_geometry_image(m.mesh, *m.uv, 5), InvalidInput);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TEST(FuzzRegressions, ChartThatDoesNotTileTheSquareIsRefused) {
  // Every UV triangle degenerate: no grid point is covered (fuzz_uv_obj, heap overflow before).
  const io::LoadedMesh m = io::parse_obj(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nf 1/1 2/2 4/4\nf 1/1 4/4 3/3\n");
  ASSERT_TRUE(m.uv.has_value());
  UvMap flat = *m.uv;
  flat.uv.col(1).setZero();  // collapse all UVs onto the bottom side
  EXPECT_THROW(remesh_geometry_image(m.mesh, flat, 9), InvalidInput);
}

// Our own PLY reader: the three encodings give the same mesh; lists, extra properties and other
// elements are read past; every malformed case names its problem.
TEST(Ply, AsciiAndBinaryEncodingsReadTheSameMesh) {
  const std::string head =
      "element vertex 4\nproperty double x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "element face 2\nproperty list uchar int vertex_indices\nproperty float quality\n"
      "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  const std::string ascii = "ply\nformat ascii 1.0\ncomment made by hand\n" + head +
                            "0 0 0 255\n1 0 0 0\n1 1 0 0\n0 1 0.5 7\n3 0 1 2 0.5\n4 0 2 3 1 1\n1 2\n";
  auto binary = [&](bool big) {
    std::string b = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") + " 1.0\n" + head;
    auto put = [&](const void* p, int n) {
      std::string x(static_cast<const char*>(p), static_cast<size_t>(n));
      if (big) std::reverse(x.begin(), x.end());
      b += x;
    };
    const double xs[4] = {0, 1, 1, 0};
    const float ys[4] = {0, 0, 1, 1}, zs[4] = {0, 0, 0, 0.5f};
    for (int v = 0; v < 4; ++v) {
      put(&xs[v], 8), put(&ys[v], 4), put(&zs[v], 4);
      b += '\x07';
    }
    const std::vector<std::vector<int>> faces{{0, 1, 2}, {0, 2, 3, 1}};
    for (const auto& f : faces) {
      b += static_cast<char>(f.size());
      for (int i : f) put(&i, 4);
      const float q = 1;
      put(&q, 4);
    }
    const int e[2] = {1, 2};
    put(&e[0], 4), put(&e[1], 4);
    return b;
  };
  const io::LoadedMesh a = io::parse_ply(ascii, "a.ply"), le = io::parse_ply(binary(false), "le.ply"), be = io::parse_ply(binary(true), "be.ply");
  for (const io::LoadedMesh* m : {&a, &le, &be}) {
    EXPECT_EQ(m->format, "ply");
    EXPECT_EQ(m->mesh.n_vertices(), 4);
    EXPECT_EQ(m->mesh.n_faces(), 3);  // the quad is fan-split
    EXPECT_EQ(m->polygons_split, 1);
    EXPECT_DOUBLE_EQ(m->mesh.V(3, 2), 0.5);
    EXPECT_EQ(m->mesh.F(2, 2), 1);
  }
  // The same file through load_mesh_bytes (uploads) and from disk.
  EXPECT_EQ(io::load_mesh_bytes(binary(true), "x.ply").mesh.F, a.mesh.F);
}

TEST(Ply, MalformedFilesNameTheirProblem) {
  auto msg = [](const std::string& text) {
    try {
      io::parse_ply(text, "m.ply");
    } catch (const IoError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::string v3 = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  EXPECT_THAT(msg("plx\n"), ::testing::HasSubstr("not a PLY"));
  EXPECT_THAT(msg("ply\nformat ascii 2.0\nend_header\n"), ::testing::HasSubstr("unsupported PLY format"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3), ::testing::HasSubstr("no end_header"));
  EXPECT_THAT(msg("ply\n" + v3 + "end_header\n"), ::testing::HasSubstr("no format"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n0\n0\n0\n"), ::testing::HasSubstr("no x, y and z"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\nproperty float x\nend_header\n"), ::testing::HasSubstr("before any element"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\nelement vertex x\nend_header\n"), ::testing::HasSubstr("not a number"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\nbogus line\nend_header\n"), ::testing::HasSubstr("unknown PLY header line"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + "end_header\n0 0 0\n1 0 0\n0 1\n"), ::testing::HasSubstr("truncated"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + "end_header\n0 0 0\n1 0 0\n0 1 zz\n"), ::testing::HasSubstr("expected a number"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + "end_header\n0 0 0\n1 0 0\n0 1 nan\n"), ::testing::HasSubstr("NaN"));
  const std::string f1 = "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + f1 + "3 0 1 7\n"), ::testing::HasSubstr("out of range"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + f1 + "2 0 1\n"), ::testing::HasSubstr("need at least 3"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + f1 + "3 0 1 -2\n"), ::testing::HasSubstr("vertex index -2"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + f1 + "3 0 1 1.5\n"), ::testing::HasSubstr("vertex index 1.5"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + "element face 1\nproperty int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3\n"),
              ::testing::HasSubstr("no vertex_indices list"));
  EXPECT_THAT(msg("ply\nformat ascii 1.0\n" + v3 + "end_header\n0 0 0\n1 0 0\n0 1 0\n"), ::testing::HasSubstr("no faces"));
  // A list count bigger than the file: refused before reading on.
  std::string big = "ply\nformat binary_little_endian 1.0\n" + v3 + "element face 1\nproperty list uint int vertex_indices\nend_header\n";
  big += std::string(36, '\0') + std::string("\xff\xff\xff\x7f", 4);
  EXPECT_THAT(msg(big), ::testing::HasSubstr("list of"));
}

TEST(FuzzRegressions, PlyElementWithoutPropertiesIsSkippedWhateverItsCount) {
  // fuzz_ply: an element with 1.4e16 entries and no properties looped for ever.
  const io::LoadedMesh m = io::parse_ply(
      "ply\nformat ascii 1.0\nelement junk 14611600000000000\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(m.mesh.n_faces(), 1);
}

TEST(FuzzRegressions, PlyHeaderWithHugeCountsFailsFast) {
  const std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\nproperty float x\n"
                          "property float y\nproperty float z\nend_header\n" + std::string(64, '\1');
  try {
    io::parse_ply(ply);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("too short"));
  }
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

TEST(FuzzRegressions, AssimpContainerChecksRejectHostileFiles) {
  // A 290-byte ASCII PLY whose header runs into face lines made Assimp loop forever.
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                          "property double z\nelement face 1\nproperty list uchar int vertex_indices\n3 0 1 2\n0 0 0\n"
                          "1 0 0\n0 1end_header\n";
  EXPECT_THROW(io::parse_ply(ply), IoError);
  // A property line without a name made Assimp free memory it never allocated.
  EXPECT_THROW(io::parse_ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty double\nend_header\n0\n"),
               IoError);
  // Stray text in an ASCII PLY body made Assimp grow to 12 GB.
  EXPECT_THROW(io::parse_ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nend_header\n3] 3 4 vertex\n"), IoError);
  // A GLB whose header length disagrees with its size made Assimp allocate 3.4 GB.
  std::string glb = "glTF";
  const std::uint32_t v2 = 2, len = 532;
  glb.append(reinterpret_cast<const char*>(&v2), 4).append(reinterpret_cast<const char*>(&len), 4).append(128, '\0');
  EXPECT_THROW(io::parse_with_assimp(glb, "glb"), IoError);
  // Binary STL shorter than its triangle count.
  std::string stl(84, '\0');
  const std::uint32_t n = 1000;
  std::memcpy(&stl[80], &n, 4);
  EXPECT_THROW(io::parse_with_assimp(stl, "stl"), IoError);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

// Issue 19, items 6 and 7: writes never follow a planted link, never replace what is not a regular
// file, and a symlinked output writes its target.
TEST(Io, AtomicWritesRefuseDevicesAndFollowOnlyTheOutputsOwnLink) {
  namespace fs = std::filesystem;
  const std::string dir = test::temp_dir("atomic");
  // A FIFO (a device would do the same) is refused, not replaced by a regular file.
  const std::string fifo = dir + "/pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THAT([&] { io::write_file_atomic(fifo, "x"); },
              testing::ThrowsMessage<IoError>(testing::HasSubstr("not a regular file")));
  EXPECT_TRUE(fs::is_fifo(fifo));
  // The output's own symlink: its target gets the content, the link stays a link.
  const std::string target = dir + "/target.txt", link = dir + "/link.txt";
  std::ofstream(target) << "old";
  fs::create_symlink(target, link);
  io::write_file_atomic(link, "new");
  EXPECT_TRUE(fs::is_symlink(link));
  std::ifstream in(target);
  std::string got((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(got, "new");
  // A dangling link: its target is created, the link stays.
  const std::string dangling = dir + "/dangling.txt";
  fs::create_symlink("made.txt", dangling);
  io::write_file_atomic(dangling, "made");
  EXPECT_TRUE(fs::is_symlink(dangling));
  EXPECT_TRUE(fs::is_regular_file(dir + "/made.txt"));
  // A link planted where the old scheme put its temporary file (.NAME.tmp.PID) is never followed.
  const std::string victim = dir + "/victim.txt";
  std::ofstream(victim) << "precious";
  fs::create_symlink(victim, dir + "/.out.obj.tmp." + std::to_string(::getpid()));
  io::write_file_atomic(dir + "/out.obj", "data");
  std::ifstream v(victim);
  std::string kept((std::istreambuf_iterator<char>(v)), {});
  EXPECT_EQ(kept, "precious");
  // No temporary file is left behind.
  int tmp_files = 0;
  for (const auto& e : fs::directory_iterator(dir))
    tmp_files += e.path().filename().string().find(".tmp.") != std::string::npos && !fs::is_symlink(e.symlink_status());
  EXPECT_EQ(tmp_files, 0);
}

}  // namespace
}  // namespace uvbrush

namespace uvbrush {
namespace {

// Issue 19, item 9: no silent corruption in OBJ; legal OBJ accepted.
TEST(Io, ObjBomCommentsContinuationsAndUnknownStatements) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  // A byte-order mark used to swallow the first "v" (every index shifted by one).
  const io::LoadedMesh bom = io::parse_obj("\xEF\xBB\xBF" + tri + "f 1 2 3\n", "bom.obj");
  EXPECT_EQ(bom.mesh.n_vertices(), 3);
  EXPECT_EQ(bom.mesh.V(0, 0), 0.0);
  EXPECT_EQ(bom.mesh.V(1, 0), 1.0);
  // A trailing comment on a face line and a '\' continuation are legal OBJ.
  EXPECT_EQ(io::parse_obj(tri + "f 1 2 3 # the only face\n", "c.obj").mesh.n_faces(), 1);
  const io::LoadedMesh cont = io::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 \\\n 4 3\ng x\n", "cont.obj");
  EXPECT_EQ(cont.mesh.n_faces(), 2);
  // Harmless statements are skipped; anything else is an error naming file:line.
  EXPECT_EQ(io::parse_obj("mtllib a.mtl\no obj\n" + tri + "vn 0 0 1\ns off\nusemtl m\nf 1//1 2//1 3//1\n", "ok.obj").mesh.n_faces(), 1);
  EXPECT_THAT([&] { io::parse_obj(tri + "f 1 2 3\nfoo 1 2\n", "bad.obj"); },
              testing::ThrowsMessage<IoError>(testing::HasSubstr("bad.obj:5: unknown statement 'foo'")));
  // A selection nested 100,000 levels deep is refused while parsing, before anything recurses on it.
  const std::string deep = "{\"adjust\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  EXPECT_THAT([&] { io::parse_selection_json(deep, "deep.json"); },
              testing::ThrowsMessage<IoError>(testing::HasSubstr("deeper than 64")));
  EXPECT_THAT([&] { io::parse_obj(tri + std::string("f\0 1 2 3\n", 9), "nul.obj"); },
              testing::ThrowsMessage<IoError>(testing::HasSubstr("nul.obj:4: unknown statement")));
}


TEST(Io, InputsThatAreNotRegularFilesAreRefusedByName) {
  // Issue 19 item 10: a FIFO blocked forever, /dev/zero was read until memory ran out, a link loop
  // said "file not found".
  namespace fs = std::filesystem;
  const std::string dir = test::temp_dir("inputs");
  const std::string fifo = dir + "/pipe.obj";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto refused = [](const std::string& path, const std::string& why) {
    EXPECT_THAT([&] { io::load_mesh(path); }, testing::ThrowsMessage<IoError>(testing::HasSubstr(why))) << path;
  };
  refused(fifo, "not a regular file (a FIFO)");
  EXPECT_THAT([&] { io::read_input_file("/dev/zero"); }, testing::ThrowsMessage<IoError>(testing::HasSubstr("a device")));
  fs::create_symlink(dir + "/b.obj", dir + "/a.obj");
  fs::create_symlink(dir + "/a.obj", dir + "/b.obj");
  refused(dir + "/a.obj", "symbolic link loop");
  fs::create_symlink(dir + "/nowhere.obj", dir + "/dangling.obj");
  refused(dir + "/dangling.obj", "dangling symbolic link");
  refused(dir + "/absent.obj", "file not found");
  EXPECT_THAT([&] { io::read_input_file(dir); }, testing::ThrowsMessage<IoError>(testing::HasSubstr("is a directory")));
  EXPECT_THAT([&] { io::read_selection(fifo + ".json"); }, testing::ThrowsMessage<IoError>(testing::HasSubstr("file not found")));
  ASSERT_EQ(::mkfifo((dir + "/sel.json").c_str(), 0600), 0);
  EXPECT_THAT([&] { io::read_selection(dir + "/sel.json"); }, testing::ThrowsMessage<IoError>(testing::HasSubstr("a FIFO")));
}

TEST(Io, AWriteKilledMidwayLeavesNoTemporaryFile) {
  // Issue 19 item 10: SIGKILL left `.NAME.tmp.*` behind. The content now goes to an unnamed
  // O_TMPFILE file that gets a name only when complete.
  namespace fs = std::filesystem;
  const std::string dir = test::temp_dir("killed");
  const std::string out = dir + "/big.bin";
  bool caught_midway = false;
  for (std::size_t mb = 64; mb <= 512 && !caught_midway; mb *= 2) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const std::string content(mb << 20, 'x');
      io::write_file_atomic(out, content);
      ::_exit(0);
    }
    // Kill it while its unnamed file is open (/proc/PID/fd shows "DIR/#N (deleted)").
    const auto t0 = std::chrono::steady_clock::now();
    while (!caught_midway && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
      std::error_code ec;
      for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(child) + "/fd", ec)) {
        const std::string to = fs::read_symlink(e.path(), ec).string();
        if (to.rfind(dir + "/#", 0) == 0) caught_midway = true;
      }
      if (ec) break;  // the child is gone
    }
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    fs::remove(out);
  }
  ASSERT_TRUE(caught_midway) << "the writer never had its temporary file open";
  EXPECT_TRUE(fs::is_empty(dir)) << "a killed write left a file behind";
}


TEST(FuzzRegressions, DeepGltfJsonNeverReachesAssimp) {
  // Assimp's JSON reader recurses: 100,000 levels of nesting are refused first (issue 19 item 1).
  const std::string dir = test::temp_dir("deepgltf");
  const std::string json = R"({"asset":{"version":"2.0"},"x":)" + std::string(100000, '[') + std::string(100000, ']') + "}";
  std::ofstream(dir + "/deep.gltf") << json;
  EXPECT_THAT([&] { io::load_mesh(dir + "/deep.gltf"); }, testing::ThrowsMessage<IoError>(testing::HasSubstr("deeper than 64")));
  std::string padded = json;
  while (padded.size() % 4) padded += ' ';
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string glb = "glTF" + u32(2) + u32(static_cast<std::uint32_t>(20 + padded.size())) +
                          u32(static_cast<std::uint32_t>(padded.size())) + "JSON" + padded;
  EXPECT_THAT([&] { io::load_mesh_bytes(glb, "deep.glb"); }, testing::ThrowsMessage<IoError>(testing::HasSubstr("deeper than 64")));
}

}  // namespace
}  // namespace uvbrush
