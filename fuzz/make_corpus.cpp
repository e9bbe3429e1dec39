// Writes the seed corpora of the fuzz targets from small generated meshes.
#include <cstring>
#include <filesystem>
#include <iostream>

#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace uvbrush;
  const fs::path root = argc > 1 ? argv[1] : "fuzz-corpus";
  for (const char* d : {"obj", "off", "ply", "assimp_stl", "assimp_glb", "selection", "uv_obj", "labels", "server", "http"})
    fs::create_directories(root / d);
  const TriMesh shapes[] = {generate_cube(1), generate_grid(2), generate_sphere(1), generate_torus(3)};
  int k = 0;
  for (const TriMesh& m : shapes) {
    const std::string name = std::to_string(k++);
    io::write_obj((root / "obj" / (name + ".obj")).string(), m);
    std::string off = "OFF\n" + std::to_string(m.n_vertices()) + " " + std::to_string(m.n_faces()) + " 0\n";
    for (int v = 0; v < m.n_vertices(); ++v)
      off += io::format_double(m.V(v, 0)) + " " + io::format_double(m.V(v, 1)) + " " + io::format_double(m.V(v, 2)) + "\n";
    for (int f = 0; f < m.n_faces(); ++f)
      off += "3 " + std::to_string(m.F(f, 0)) + " " + std::to_string(m.F(f, 1)) + " " + std::to_string(m.F(f, 2)) + "\n";
    io::write_file_atomic((root / "off" / (name + ".off")).string(), off);
    io::write_ply_face_colors((root / "ply" / (name + ".ply")).string(), m, Eigen::MatrixX3i::Constant(m.n_faces(), 3, 128));
    std::string stl = "solid s\n";
    for (int f = 0; f < m.n_faces(); ++f) {
      stl += "facet normal 0 0 1\nouter loop\n";
      for (int c = 0; c < 3; ++c)
        stl += "vertex " + io::format_double(m.V(m.F(f, c), 0)) + " " + io::format_double(m.V(m.F(f, c), 1)) + " " +
               io::format_double(m.V(m.F(f, c), 2)) + "\n";
      stl += "endloop\nendfacet\n";
    }
    io::write_file_atomic((root / "assimp_stl" / (name + ".stl")).string(), stl + "endsolid s\n");
  }
  // A minimal binary glTF (one triangle): header, JSON chunk, BIN chunk.
  {
    const std::string json =
        R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":42}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","max":[1,1,0],"min":[0,0,0]},{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}  )";
    std::string padded_json = json;
    while (padded_json.size() % 4) padded_json += ' ';
    std::string bin(44, '\0');
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const unsigned short idx[3] = {0, 1, 2};
    std::memcpy(bin.data(), pos, 36);
    std::memcpy(bin.data() + 36, idx, 6);
    auto u32 = [](std::uint32_t x) { return std::string(reinterpret_cast<const char*>(&x), 4); };
    const std::string body = u32(static_cast<std::uint32_t>(padded_json.size())) + "JSON" + padded_json +
                             u32(static_cast<std::uint32_t>(bin.size())) + std::string("BIN\0", 4) + bin;
    io::write_file_atomic((root / "assimp_glb" / "tri.glb").string(),
                          "glTF" + u32(2) + u32(static_cast<std::uint32_t>(12 + body.size())) + body);
  }
  io::write_file_atomic((root / "selection" / "a.json").string(), io::selection_json({{1, 2, 3}, {7}}));
  io::write_file_atomic((root / "selection" / "b.json").string(), "{\"adjust\": [0]}\n");
  // Issue 19 item 1: 100,000 levels of nesting overflowed the stack (fuzz_selection nests 0xFF inputs).
  io::write_file_atomic((root / "selection" / "deep.json").string(),
                        "{\"adjust\": " + std::string(100000, '[') + std::string(100000, ']') + "}");
  io::write_file_atomic((root / "selection" / "deep_mode.bin").string(), std::string("\xff\x64[0]"));
  // HTTP requests: method, path, two header bytes, body (fuzz_http.cpp).
  for (const auto& [name, bytes] : std::initializer_list<std::pair<const char*, std::string>>{
           {"health", std::string("\x00\x00\x00\x07")},
           {"session_token", std::string("\x01\x01\x10\x00{}")},
           {"session_cookie", std::string("\x01\x01\x20\x00{}")},
           {"foreign_host", std::string("\x00\x02\x11\x00")},
           {"foreign_origin", std::string("\x01\x01\x14\x00{}")},
           {"generate", std::string("\x01\x03\x10\x00{\"shape\":\"torus\",\"n\":3}")},
           {"gzip_chunked", std::string("\x01\x01\x10\x18{}")},
           {"slow_head", std::string("\x00\x00\x10\x47")}})
    io::write_file_atomic((root / "http" / name).string(), bytes);
  io::write_file_atomic((root / "labels" / "a.dmat").string(), "1 8\n-1\n0\n0\n1\n2\n-1\n0\n1\n");
  const TriMesh grid = generate_grid(3);
  const ParamResult p = parameterize_disk(grid);
  io::write_obj((root / "uv_obj" / "grid.obj").string(), p.mesh, &p.uv);
  const TriMesh cube = generate_cube(2);
  const ParamResult pc = parameterize(cube, {.grid = 5});
  io::write_obj((root / "uv_obj" / "cube.obj").string(), pc.mesh, &pc.uv);
  // Server requests: route byte, method byte, "query\0body" (fuzz_server.cpp).
  auto request = [&](const char* file, int route, int method, const std::string& query, const std::string& body) {
    std::string bytes{static_cast<char>(route), static_cast<char>(method)};
    bytes += query;
    bytes += '\0';
    bytes += body;
    io::write_file_atomic((root / "server" / file).string(), bytes);
  };
  request("state", 0, 0, "", "");
  request("load", 1, 1, "name=a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  request("generate", 2, 1, "", R"({"shape":"torus","n":6})");
  request("sharp", 4, 1, "", R"({"angle":30})");
  request("selection", 5, 1, "", R"({"adjust":[1,2,3],"fixed":[9]})");
  request("param", 6, 1, "", R"({"grid":33,"domain":"square"})");
  request("assist", 7, 1, "", R"({"solver":"spring","selection":{"adjust":[0,1,2]}})");
  request("remesh", 8, 1, "", R"({"which":"initial","grid":33})");
  request("preview", 11, 1, "", R"({"strength":2,"selection":{"adjust":[4,5]}})");
  request("uv", 12, 0, "which=initial", "");
  request("export", 14, 0, "what=obj&which=initial", "");
  std::cout << "corpus written to " << root << "\n";
  return 0;
}
