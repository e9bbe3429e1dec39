// `uvbrush batch` through the real CLI (a worker process per mesh), the EXR / NPY geometry images
// read back with OpenEXR, and the glTF / PLY writers read back with tinygltf and our PLY reader.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "test_meshes.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/batch.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/version.h"

namespace uvbrush {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct Exr {
  int width = 0, height = 0;
  std::vector<float> rgb;
};

/// Reads a float RGB EXR with the OpenEXR library (not our writer's code).
Exr read_exr(const std::string& path) {
  Imf::InputFile file(path.c_str());
  const Imath::Box2i dw = file.header().dataWindow();
  Exr e;
  e.width = dw.max.x - dw.min.x + 1, e.height = dw.max.y - dw.min.y + 1;
  e.rgb.assign(static_cast<size_t>(e.width) * e.height * 3, -1.f);
  for (const char* c : {"R", "G", "B"}) EXPECT_EQ(file.header().channels().findChannel(c)->type, Imf::FLOAT) << c;
  Imf::FrameBuffer fb;
  char* base = reinterpret_cast<char*>(e.rgb.data());
  const size_t xs = 3 * sizeof(float), ys = xs * e.width;
  fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
  fb.insert("G", Imf::Slice(Imf::FLOAT, base + 4, xs, ys));
  fb.insert("B", Imf::Slice(Imf::FLOAT, base + 8, xs, ys));
  file.setFrameBuffer(fb);
  file.readPixels(dw.min.y, dw.max.y);
  return e;
}

/// The complete lines of a results file (a line being appended right now is not counted).
std::vector<nlohmann::json> read_lines(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (in.eof()) break;  // no newline yet
    try {
      out.push_back(nlohmann::json::parse(line));
    } catch (const std::exception&) {
      ADD_FAILURE() << "a results line does not parse: " << line;
    }
  }
  return out;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(GeometryImageFiles, ExrAndNpyHoldTheSamplesRowsFromTheTop) {
  const TriMesh torus = generate_torus(24);
  Project project(torus);
  ParamOptions po;
  po.grid = 33;
  project.map(po);
  RemeshOptions ro;
  ro.grid = 33;
  ro.evaluate = false;
  const auto rm = project.remesh(MapSlot::Initial, ro);
  const GeometryImage& gi = rm->remesh.image;
  const std::string dir = test::temp_dir("gim");
  io::write_geometry_image_exr(dir + "/p.exr", dir + "/n.exr", gi);
  const Exr p = read_exr(dir + "/p.exr"), nrm = read_exr(dir + "/n.exr");
  ASSERT_EQ(p.width, 33);
  ASSERT_EQ(p.height, 33);
  double worst = 0, worst_n = 0;
  for (int j = 0; j < 33; ++j)
    for (int i = 0; i < 33; ++i)
      for (int c = 0; c < 3; ++c) {
        const size_t px = (static_cast<size_t>(32 - j) * 33 + i) * 3 + c;
        worst = std::max(worst, std::abs(p.rgb[px] - gi.positions(j * 33 + i, c)));
        worst_n = std::max(worst_n, std::abs(nrm.rgb[px] - gi.normals(j * 33 + i, c)));
      }
  EXPECT_LT(worst, 1e-6);  // float32 of the doubles
  EXPECT_LT(worst_n, 1e-6);
  Imf::InputFile f((dir + "/p.exr").c_str());
  const auto* comment = f.header().findTypedAttribute<Imf::StringAttribute>("comments");
  ASSERT_NE(comment, nullptr);
  EXPECT_THAT(comment->value(), HasSubstr("n = 33"));

  io::write_geometry_image_npy(dir + "/p.npy", "", gi);
  const std::string npy = slurp(dir + "/p.npy");
  ASSERT_GT(npy.size(), 128u);
  EXPECT_EQ(npy.substr(0, 6), "\x93NUMPY");
  const size_t header = static_cast<unsigned char>(npy[8]) | (static_cast<unsigned char>(npy[9]) << 8);
  EXPECT_EQ((10 + header) % 64, 0u);
  EXPECT_THAT(npy.substr(10, header), HasSubstr("'shape': (33, 33, 3)"));
  EXPECT_EQ(npy.size(), 10 + header + 33 * 33 * 3 * 4);
  float first[3];
  std::memcpy(first, npy.data() + 10 + header, sizeof first);  // row 0 = v = 1: sample (0, n - 1)
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(first[c], static_cast<float>(gi.positions(32 * 33, c)));
}

TEST(MeshWriters, GlbAndGltfCarryPositionsNormalsAndTheUvsReadBackByTinygltf) {
  const TriMesh torus = generate_torus(16);
  Project project(torus);
  const auto map = project.map();
  const std::string dir = test::temp_dir("glb");
  for (const std::string ext : {"glb", "gltf"}) {
    const std::string path = dir + "/m." + ext;
    io::write_mesh(path, map->mesh, &map->uv);
    tinygltf::TinyGLTF loader;
    tinygltf::Model model;
    std::string err, warn;
    const bool ok = ext == "glb" ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                                 : loader.LoadASCIIFromFile(&model, &err, &warn, path);
    ASSERT_TRUE(ok) << err;
    ASSERT_EQ(model.meshes.size(), 1u);
    const tinygltf::Primitive& prim = model.meshes[0].primitives.at(0);
    for (const char* k : {"POSITION", "NORMAL", "TEXCOORD_0"}) ASSERT_TRUE(prim.attributes.count(k)) << k;
    auto floats = [&](int accessor, int comps) {
      const tinygltf::Accessor& a = model.accessors[accessor];
      const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
      const unsigned char* d = model.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset;
      std::vector<float> out(a.count * comps);
      std::memcpy(out.data(), d, out.size() * 4);
      return out;
    };
    const std::vector<float> pos = floats(prim.attributes.at("POSITION"), 3), nor = floats(prim.attributes.at("NORMAL"), 3),
                             tex = floats(prim.attributes.at("TEXCOORD_0"), 2);
    const tinygltf::Accessor& ia = model.accessors[prim.indices];
    ASSERT_EQ(ia.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
    ASSERT_EQ(static_cast<int>(ia.count), 3 * map->mesh.n_faces());
    const tinygltf::BufferView& iv = model.bufferViews[ia.bufferView];
    const auto* idx = reinterpret_cast<const std::uint32_t*>(model.buffers[0].data.data() + iv.byteOffset);
    double worst_p = 0, worst_t = 0, worst_n = 0;
    for (int f = 0; f < map->mesh.n_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t i = idx[3 * f + k];
        for (int c = 0; c < 3; ++c) worst_p = std::max(worst_p, std::abs(pos[3 * i + c] - map->mesh.V(map->mesh.F(f, k), c)));
        worst_t = std::max(worst_t, std::abs(tex[2 * i] - map->uv.uv(map->uv.F_uv(f, k), 0)));
        worst_t = std::max(worst_t, std::abs(tex[2 * i + 1] - (1 - map->uv.uv(map->uv.F_uv(f, k), 1))));
        worst_n = std::max(worst_n, std::abs(1.0 - std::hypot(nor[3 * i], nor[3 * i + 1], nor[3 * i + 2])));
      }
    EXPECT_LT(worst_p, 1e-6) << ext;
    EXPECT_LT(worst_t, 1e-6) << ext;
    EXPECT_LT(worst_n, 1e-5) << ext;
    // Seams split vertices: more glTF vertices than mesh vertices, as many as distinct (v, uv) pairs.
    EXPECT_GT(pos.size() / 3, static_cast<size_t>(map->mesh.n_vertices()));
  }
  // Our own reader (Assimp for GLB) takes it back as the same surface.
  const io::LoadedMesh back = io::load_mesh(dir + "/m.glb");
  EXPECT_EQ(back.mesh.n_faces(), map->mesh.n_faces());
}

TEST(MeshWriters, PlyHasPerVertexSTAndAnUnknownExtensionIsRefused) {
  const TriMesh grid = generate_grid(4);
  UvMap uv;
  uv.uv = grid.V.leftCols(2);
  uv.F_uv = grid.F;
  const std::string dir = test::temp_dir("ply");
  io::write_mesh(dir + "/g.ply", grid, &uv);
  const std::string text = slurp(dir + "/g.ply");
  EXPECT_THAT(text, HasSubstr("property double s\nproperty double t\n"));
  const io::LoadedMesh back = io::load_mesh(dir + "/g.ply");
  EXPECT_TRUE(back.mesh.V.isApprox(grid.V));
  EXPECT_TRUE(back.mesh.F == grid.F);
  // Vertex v of the PLY is vertex v of the mesh, with its (s, t).
  std::istringstream body(text.substr(text.find("end_header\n") + 11));
  for (int v = 0; v < grid.n_vertices(); ++v) {
    double x, y, z, s, t;
    body >> x >> y >> z >> s >> t;
    EXPECT_DOUBLE_EQ(s, uv.uv(v, 0)) << v;
    EXPECT_DOUBLE_EQ(t, uv.uv(v, 1)) << v;
  }
  // A seam: one corner of face 0 takes another UV, so its vertex is split (appended).
  UvMap seam = uv;
  seam.uv.conservativeResize(seam.uv.rows() + 1, 2);
  seam.uv.row(seam.uv.rows() - 1) << 0.5, 0.5;
  seam.F_uv(0, 0) = static_cast<int>(seam.uv.rows()) - 1;
  EXPECT_THAT(io::ply_text(grid, &seam), HasSubstr("element vertex " + std::to_string(grid.n_vertices() + 1) + "\n"));
  EXPECT_THROW(io::write_mesh(dir + "/g.stl", grid, &uv), InvalidOption);
  EXPECT_THROW(io::write_mesh(dir + "/g.x3d", grid, &uv), InvalidOption);
  io::write_mesh(dir + "/g", grid, &uv);  // no extension: OBJ
  EXPECT_TRUE(io::load_mesh_bytes(slurp(dir + "/g"), "g.obj").uv.has_value());
  EXPECT_FALSE(fs::exists(dir + "/g.stl"));
}

TEST(Batch, IdsShardsAndManifestsAreDeterministic) {
  const std::string dir = test::temp_dir("batch-ids");
  fs::create_directories(dir + "/d/sub");
  for (const char* f : {"/d/a.obj", "/d/a.ply", "/d/sub/b.off", "/d/notes.txt", "/c d.stl"}) std::ofstream(dir + f) << "x";
  std::ofstream(dir + "/m.jsonl") << "{\"mesh\": \"d/sub/b.off\", \"id\": \"bee\", \"selection\": \"s.json\", \"meta\": {\"split\": \"train\"}}\n\n";
  // Reserved, UTF-8, long, hidden, the output folder inside the input, a dangling link.
  std::ofstream(dir + "/d/results.jsonl.obj") << "x";
  std::ofstream(dir + "/d/\xe6\xa4\x85\xe5\xad\x90.obj") << "x";
  std::ofstream(dir + "/d/" + std::string(230, 'l') + ".obj") << "x";
  fs::create_directories(dir + "/d/.hidden");
  std::ofstream(dir + "/d/.hidden/h.obj") << "x";
  fs::create_directories(dir + "/d/out/a");
  std::ofstream(dir + "/d/out/a/map.obj") << "x";
  fs::create_symlink(dir + "/nowhere.obj", dir + "/d/dangling.obj");
  io::BatchOptions o;
  o.out = dir + "/d/out";
  o.inputs = {dir + "/d", dir + "/c d.stl", dir + "/d/sub/b.off"};
  o.manifests = {dir + "/m.jsonl"};
  const auto items = io::collect_batch_items(o);
  std::vector<std::string> ids;
  for (const auto& it : items) ids.push_back(it.id);
  const std::string long_id = std::string(183, 'l') + "-";
  ASSERT_EQ(ids.size(), 9u) << ::testing::PrintToString(ids);
  EXPECT_THAT(ids, ::testing::ElementsAre("_results.jsonl", "a_obj", "a_ply", "bee", "c_d", "dangling", ::testing::StartsWith(long_id),
                                          "sub__b", "\xe6\xa4\x85\xe5\xad\x90"));
  EXPECT_EQ(ids[6].size(), 200u);
  EXPECT_EQ(items[3].selection, fs::path(dir + "/s.json").lexically_normal().string());
  EXPECT_EQ(items[3].meta["split"], "train");
  int in0 = 0;
  for (const auto& id : ids) in0 += io::in_shard(id, 0, 2);
  EXPECT_GT(in0, 0);  // both shards get some (FNV-1a of these ids)
  EXPECT_LT(in0, 9);
  o.inputs = {dir + "/d/notes.txt"};
  o.manifests.clear();
  EXPECT_THROW(io::collect_batch_items(o), IoError);
  o.inputs = {dir + "/c d.stl"};
  o.selection_dir = dir + "/no-such-folder";
  EXPECT_THROW(io::collect_batch_items(o), IoError);
  o.selection_dir.clear();
  std::ofstream(dir + "/bad.jsonl") << "{\"mesh\": \"x.obj\"}\n{\"mesh\": 3}\n";
  o.inputs = {};
  o.manifests = {dir + "/bad.jsonl"};
  try {
    io::collect_batch_items(o);
    FAIL() << "a malformed manifest line must be refused";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.jsonl:2"));
  }
  o.manifests.clear();
  o.inputs = {dir + "/nowhere"};
  EXPECT_THROW(io::collect_batch_items(o), IoError);
}

/// A small dataset: generated shapes, broken files, and fandisk with a selection.
std::string make_dataset(const std::string& dir, bool with_shared) {
  const std::string d = dir + "/meshes";
  fs::create_directories(d + "/gen");
  for (const auto& [name, mesh] : std::vector<std::pair<std::string, TriMesh>>{
           {"torus", generate_torus(20)}, {"sphere", generate_sphere(8)}, {"cube", generate_cube(6)},
           {"holes2", generate_holes(2, 3)}, {"grid", generate_grid(10)}})
    io::write_obj(d + "/gen/" + name + ".obj", mesh);
  std::ofstream(d + "/empty.obj") << "";
  std::ofstream(d + "/truncated.off") << "OFF\n4 2 0\n0 0 0\n1 0 0\n";
  std::ofstream(d + "/two_parts.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 1 2 3\nf 4 5 6\n";
  std::ofstream(d + "/text.ply") << "this is not a mesh\n";
  if (with_shared) {
    fs::create_symlink(test::shared_mesh_path("fandisk.obj"), d + "/fandisk.obj");
    fs::create_directories(dir + "/sel");
    std::ofstream(dir + "/sel/fandisk.json") << "{\"adjust\": [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], \"fixed\": [100, 101]}";
  }
  return d;
}

TEST(Batch, CliMapsGoodMeshesRecordsBrokenOnesAndWritesExr) {
  const std::string fandisk = test::shared_mesh_path("fandisk.obj");
  if (fandisk.empty()) {
    if (test::under_ci()) FAIL() << "shared meshes missing under CI";
    GTEST_SKIP() << "*** SKIPPED: ../shared/meshes absent ***";
  }
  const std::string dir = test::temp_dir("batch");
  const std::string d = make_dataset(dir, true);
  std::string out;
  ASSERT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o --jobs 2 --grid 33 --selection-dir " + dir +
                          "/sel --json 2>" + dir + "/err.txt",
                      &out),
            0)
      << slurp(dir + "/err.txt");
  const auto summary = nlohmann::json::parse(out);
  EXPECT_EQ(summary["total"], 10);
  EXPECT_EQ(summary["ok"], 6);
  EXPECT_EQ(summary["refused"], 4);
  EXPECT_EQ(summary["uvbrush_version"], version());
  const auto lines = read_lines(dir + "/o/results.jsonl");
  ASSERT_EQ(lines.size(), 10u);
  std::map<std::string, nlohmann::json> by_id;
  for (const auto& j : lines) by_id[j["id"]] = j;
  EXPECT_EQ(by_id.size(), 10u);
  for (const char* id : {"empty", "truncated", "two_parts", "text"}) {
    const auto& j = by_id.at(id);
    EXPECT_EQ(j["status"], "refused") << id;
    EXPECT_TRUE(j["message"].is_string() && !j["message"].get<std::string>().empty()) << id;
    EXPECT_TRUE(j["outputs"].is_null()) << id;
    EXPECT_TRUE(fs::exists(dir + "/o/" + id + "/done.json")) << id;
  }
  EXPECT_THAT(by_id.at("two_parts")["message"].get<std::string>(), HasSubstr("2 connected components"));
  EXPECT_EQ(by_id.at("truncated")["stage"], "load");
  for (const char* id : {"gen__torus", "gen__sphere", "gen__cube", "gen__holes2", "gen__grid", "fandisk"}) {
    const auto& j = by_id.at(id);
    ASSERT_EQ(j["status"], "ok") << id << ": " << j.dump();
    EXPECT_EQ(j["flipped"], 0) << id;
    EXPECT_EQ(j["grid"], 33) << id;
    EXPECT_GT(j["hausdorff"]["max"].get<double>(), 0) << id;
    for (const char* k : {"load", "prepare", "map", "remesh", "write", "total"}) EXPECT_TRUE(j["time_ms"].contains(k)) << id << " " << k;
    EXPECT_EQ(j["uvbrush_version"], version());
    const std::string od = dir + "/o/" + std::string(id);
    // The positions EXR equals the geometry image `uvbrush remesh` makes of the written map.
    const Exr p = read_exr(od + "/geometry_image.exr");
    ASSERT_EQ(p.width, 33);
    ASSERT_EQ(test::run(test::cli_path() + " remesh " + od + "/map.obj --grid 33 --no-hausdorff -o " + dir + "/r.obj --image " +
                        dir + "/r.png > /dev/null"),
              0);
    const std::string raw = slurp(dir + "/r.png.f32");
    ASSERT_EQ(raw.size(), 33u * 33 * 12);
    double worst = 0;
    for (int jj = 0; jj < 33; ++jj)
      for (int i = 0; i < 33; ++i)
        for (int c = 0; c < 3; ++c) {
          float f;
          std::memcpy(&f, raw.data() + ((jj * 33 + i) * 3 + c) * 4, 4);
          worst = std::max(worst, double(std::abs(f - p.rgb[((32 - jj) * 33 + i) * 3 + c])));
        }
    EXPECT_LT(worst, 1e-6) << id;
    const Exr n = read_exr(od + "/normals.exr");
    EXPECT_NEAR(std::hypot(n.rgb[0], n.rgb[1], n.rgb[2]), 1.0, 1e-4) << id;
    EXPECT_TRUE(fs::exists(od + "/report.json")) << id;
  }
  EXPECT_EQ(by_id.at("fandisk")["map"], "descent");  // the selection was found and used
  EXPECT_EQ(by_id.at("gen__torus")["map"], "initial");
  EXPECT_FALSE(fs::exists(dir + "/o/.work"));
  // A second run into the same folder without --resume is refused, naming the way out.
  std::string err;
  EXPECT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o 2>&1 >/dev/null", &err), 4);
  EXPECT_THAT(err, HasSubstr("--resume"));
  EXPECT_EQ(read_lines(dir + "/o/results.jsonl").size(), 10u);
  EXPECT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o2 --shard 2/2 2>/dev/null"), 2);
  EXPECT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o2 --format stl 2>/dev/null"), 2);
}

TEST(Batch, SigkillThenResumeProcessesOnlyTheUnfinishedMeshes) {
  const std::string dir = test::temp_dir("batch-kill");
  const std::string d = dir + "/m";
  fs::create_directories(d);
  for (int i = 0; i < 8; ++i) io::write_obj(d + "/t" + std::to_string(i) + ".obj", generate_torus(100 + 4 * i));
  // The coordinator is killed with SIGKILL once two meshes are recorded.
  const std::string cmd = test::cli_path() + " batch " + d + " --out " + dir + "/o --jobs 1 --grid 65 2>/dev/null >/dev/null & echo $!";
  std::string pid_text;
  ASSERT_EQ(test::run(cmd, &pid_text), 0);
  const int pid = std::stoi(pid_text);
  const auto t0 = std::chrono::steady_clock::now();
  while (read_lines(dir + "/o/results.jsonl").size() < 2 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  // A second run of the same shard into the folder is refused while the first one runs.
  std::string err;
  EXPECT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o --grid 65 --resume 2>&1 >/dev/null", &err), 4);
  EXPECT_THAT(err, HasSubstr("another uvbrush batch is running shard 0/1"));
  ::kill(pid, SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the worker dies with its coordinator
  const size_t before = read_lines(dir + "/o/results.jsonl").size();
  ASSERT_GE(before, 2u);
  ASSERT_LT(before, 8u) << "the batch finished before it could be killed";
  std::string out;
  ASSERT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o --jobs 2 --grid 65 --resume --json 2>/dev/null", &out), 0);
  const auto s = nlohmann::json::parse(out);
  // The kill may fall between a marker and its line: that mesh is skipped too (its line appended).
  EXPECT_GE(s["skipped"].get<size_t>(), before);
  EXPECT_LE(s["skipped"].get<size_t>(), before + 1);
  EXPECT_EQ(s["ok"].get<size_t>() + s["skipped"].get<size_t>(), 8u);
  const auto lines = read_lines(dir + "/o/results.jsonl");
  EXPECT_EQ(lines.size(), 8u);
  std::set<std::string> ids;
  for (const auto& j : lines) {
    ids.insert(j["id"]);
    EXPECT_EQ(j["status"], "ok");
  }
  EXPECT_EQ(ids.size(), 8u);
  EXPECT_FALSE(fs::exists(dir + "/o/.work"));
  // Resuming a finished run does nothing.
  ASSERT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o --grid 65 --resume --json 2>/dev/null", &out), 0);
  EXPECT_EQ(nlohmann::json::parse(out)["skipped"], 8);
  EXPECT_EQ(read_lines(dir + "/o/results.jsonl").size(), 8u);
  // Other settings are refused, naming the mesh and the setting.
  EXPECT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o --grid 33 --resume 2>&1 >/dev/null", &err), 4);
  EXPECT_THAT(err, HasSubstr("was made with grid 65 (now 33)"));
  // A deleted mesh folder runs again and keeps one line.
  fs::remove_all(dir + "/o/t3");
  ASSERT_EQ(test::run(test::cli_path() + " batch " + d + " --out " + dir + "/o --grid 65 --resume --json 2>/dev/null", &out), 0);
  EXPECT_EQ(nlohmann::json::parse(out)["ok"], 1);
  EXPECT_EQ(read_lines(dir + "/o/results.jsonl").size(), 8u);
  EXPECT_TRUE(fs::exists(dir + "/o/t3/geometry_image.exr"));
}

TEST(Batch, TwoShardsGiveTheOutputsOfOneRunAndATimeLimitIsRecorded) {
  const std::string dir = test::temp_dir("batch-shard");
  const std::string d = make_dataset(dir, false);
  const std::string base = test::cli_path() + " batch " + d + " --grid 33 --no-hausdorff --quiet ";
  ASSERT_EQ(test::run(base + "--out " + dir + "/one --jobs 2 > /dev/null"), 0);
  ASSERT_EQ(test::run("(" + base + "--out " + dir + "/two --jobs 1 --shard 0/2 & " + base + "--out " + dir +
                      "/two --jobs 1 --shard 1/2 & wait) > /dev/null"),
            0);
  const auto one = read_lines(dir + "/one/results.jsonl"), two = read_lines(dir + "/two/results.jsonl");
  ASSERT_EQ(one.size(), 9u);
  ASSERT_EQ(two.size(), 9u);
  std::map<std::string, std::string> status_one, status_two;
  for (const auto& j : one) status_one[j["id"]] = j["status"];
  for (const auto& j : two) status_two[j["id"]] = j["status"];
  EXPECT_EQ(status_one, status_two);
  for (const auto& [id, st] : status_one) {
    if (st != "ok") continue;
    for (const char* f : {"map.obj", "geometry_image.exr", "normals.exr"})
      EXPECT_EQ(slurp(dir + "/one/" + id + "/" + f), slurp(dir + "/two/" + id + "/" + f)) << id << "/" << f;
  }
  // A mesh over the time limit is killed and recorded; the others go on.
  fs::create_directories(dir + "/big");
  // 640k faces: about 20 s here, several times the limit even on a machine five times faster (a 160k-face torus
  // finished inside 3 s on CI).
  io::write_obj(dir + "/big/large.obj", generate_torus(800));
  io::write_obj(dir + "/big/small.obj", generate_torus(6));  // well inside the limit, also under ASan
  std::string out;
  ASSERT_EQ(test::run(test::cli_path() + " batch " + dir + "/big --out " + dir + "/tl --time-limit 3 --no-hausdorff --format glb --npy --json 2>/dev/null", &out), 0);
  const auto s = nlohmann::json::parse(out);
  EXPECT_EQ(s["timeout"], 1);
  EXPECT_EQ(s["ok"], 1);
  for (const auto& j : read_lines(dir + "/tl/results.jsonl"))
    if (j["id"] == "large") {
      EXPECT_EQ(j["status"], "timeout");
      EXPECT_THAT(j["message"].get<std::string>(), HasSubstr("time limit"));
      EXPECT_FALSE(fs::exists(dir + "/tl/large/geometry_image.exr"));
    } else {
      EXPECT_EQ(j["outputs"]["map"], "map.glb");
      tinygltf::TinyGLTF loader;
      tinygltf::Model model;
      std::string err, warn;
      EXPECT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, dir + "/tl/small/map.glb")) << err;
      EXPECT_EQ(slurp(dir + "/tl/small/geometry_image.npy").size() % 64, (64 * 64 * 3 * 4) % 64);
      EXPECT_TRUE(fs::exists(dir + "/tl/small/normals.npy"));
    }
  // --retry-failed runs the timed-out mesh again (and it times out again): still one line per mesh.
  ASSERT_EQ(test::run(test::cli_path() + " batch " + dir + "/big --out " + dir + "/tl --time-limit 3 --no-hausdorff --format glb --npy --resume --retry-failed --json 2>/dev/null", &out), 0);
  const auto again = nlohmann::json::parse(out);
  EXPECT_EQ(again["skipped"], 1);
  EXPECT_EQ(again["timeout"], 1);
  EXPECT_EQ(read_lines(dir + "/tl/results.jsonl").size(), 2u);
}

}  // namespace
}  // namespace uvbrush
