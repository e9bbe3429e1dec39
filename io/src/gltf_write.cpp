// glTF 2.0 / GLB and PLY output of a mesh with its UV map. glTF goes through tinygltf (Debian's
// libtinygltf-dev); both split vertices where a UV seam gives one position several UVs.
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/geometry.h"

namespace uvbrush::io {
namespace {

/// Output vertex v < #V is input vertex v (with the UV of its first corner; unreferenced vertices
/// are kept), then one appended vertex per further distinct (vertex, UV) pair of the corners.
struct SplitMesh {
  std::vector<int> vertex;   ///< input vertex of each output vertex
  std::vector<int> uv;       ///< UV index of each output vertex (-1: none)
  std::vector<std::uint32_t> indices;  ///< 3 per face
};

SplitMesh split_by_uv(const TriMesh& mesh, const UvMap* uv) {
  if (uv && (uv->F_uv.rows() != mesh.F.rows())) throw InvalidInput("write: the UV map has another face count than the mesh");
  SplitMesh s;
  const int nv = mesh.n_vertices();
  s.vertex.resize(nv);
  s.uv.assign(nv, -1);
  for (int v = 0; v < nv; ++v) s.vertex[v] = v;
  std::map<std::pair<int, int>, std::uint32_t> extra;
  s.indices.reserve(static_cast<size_t>(mesh.n_faces()) * 3);
  for (int f = 0; f < mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k), t = uv ? uv->F_uv(f, k) : -1;
      if (v < 0 || v >= nv || (uv && (t < 0 || t >= uv->uv.rows())))
        throw InvalidInput("write: face " + std::to_string(f) + " has an index out of range");
      if (s.uv[v] < 0 || s.uv[v] == t || !uv) {
        s.uv[v] = t;
        s.indices.push_back(static_cast<std::uint32_t>(v));
        continue;
      }
      const auto [it, fresh] = extra.try_emplace({v, t}, static_cast<std::uint32_t>(s.vertex.size()));
      if (fresh) s.vertex.push_back(v), s.uv.push_back(t);
      s.indices.push_back(it->second);
    }
  return s;
}

/// Area-weighted vertex normals of the mesh (unit; +z where no face has area).
Eigen::MatrixX3d vertex_normals(const TriMesh& mesh) {
  Eigen::MatrixX3d n = Eigen::MatrixX3d::Zero(mesh.n_vertices(), 3);
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const Eigen::RowVector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    const Eigen::RowVector3d w = (b - a).cross(c - a);  // |w| = 2 area
    for (int k = 0; k < 3; ++k) n.row(mesh.F(f, k)) += w;
  }
  for (int v = 0; v < n.rows(); ++v) {
    const double len = n.row(v).norm();
    if (len > 0) n.row(v) /= len;
    else n.row(v) = Eigen::RowVector3d(0, 0, 1);  // unused or on zero-area faces only: glTF wants unit normals
  }
  return n;
}

/// Appends `data` 4-byte aligned; returns its offset.
template <class T>
size_t append_bytes(std::vector<unsigned char>& buf, const std::vector<T>& data) {
  while (buf.size() % 4) buf.push_back(0);
  const size_t at = buf.size();
  buf.resize(at + data.size() * sizeof(T));
  std::memcpy(buf.data() + at, data.data(), data.size() * sizeof(T));
  return at;
}

/// Adds a buffer view + accessor over `data` (already appended at `offset`); returns the accessor.
int add_accessor(tinygltf::Model& m, size_t offset, size_t bytes, int target, int component, int type, size_t count,
                 std::vector<double> min = {}, std::vector<double> max = {}) {
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = bytes;
  view.target = target;
  m.bufferViews.push_back(view);
  tinygltf::Accessor acc;
  acc.bufferView = static_cast<int>(m.bufferViews.size()) - 1;
  acc.componentType = component;
  acc.type = type;
  acc.count = count;
  acc.minValues = std::move(min);
  acc.maxValues = std::move(max);
  m.accessors.push_back(acc);
  return static_cast<int>(m.accessors.size()) - 1;
}

std::string gltf_bytes(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3d* normals, bool binary,
                       const std::string& name) {
  const SplitMesh s = split_by_uv(mesh, uv);
  const Eigen::MatrixX3d vn = normals ? *normals : vertex_normals(mesh);
  if (vn.rows() != mesh.n_vertices()) throw InvalidInput("write: need one normal per vertex");
  const size_t nv = s.vertex.size();
  std::vector<float> pos(nv * 3), nor(nv * 3), tex(uv ? nv * 2 : 0);
  std::vector<double> lo(3, 0), hi(3, 0);
  for (size_t i = 0; i < nv; ++i) {
    for (int c = 0; c < 3; ++c) {
      pos[i * 3 + c] = static_cast<float>(mesh.V(s.vertex[i], c));
      nor[i * 3 + c] = static_cast<float>(vn(s.vertex[i], c));
      lo[c] = i ? std::min(lo[c], double(pos[i * 3 + c])) : pos[i * 3 + c];
      hi[c] = i ? std::max(hi[c], double(pos[i * 3 + c])) : pos[i * 3 + c];
    }
    if (uv) {  // glTF's texture origin is the top-left: t = 1 - v
      tex[i * 2] = s.uv[i] < 0 ? 0.f : static_cast<float>(uv->uv(s.uv[i], 0));
      tex[i * 2 + 1] = s.uv[i] < 0 ? 1.f : static_cast<float>(1.0 - uv->uv(s.uv[i], 1));
    }
  }
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "uvbrush";
  m.buffers.emplace_back();
  std::vector<unsigned char>& buf = m.buffers[0].data;
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  size_t at = append_bytes(buf, pos);
  prim.attributes["POSITION"] = add_accessor(m, at, pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                             TINYGLTF_TYPE_VEC3, nv, lo, hi);
  at = append_bytes(buf, nor);
  prim.attributes["NORMAL"] = add_accessor(m, at, nor.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                           TINYGLTF_TYPE_VEC3, nv);
  if (uv) {
    at = append_bytes(buf, tex);
    prim.attributes["TEXCOORD_0"] = add_accessor(m, at, tex.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER,
                                                 TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, nv);
  }
  at = append_bytes(buf, s.indices);
  prim.indices = add_accessor(m, at, s.indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, s.indices.size());
  while (buf.size() % 4) buf.push_back(0);
  tinygltf::Mesh gm;
  gm.name = name;
  gm.primitives.push_back(prim);
  m.meshes.push_back(gm);
  tinygltf::Node node;
  node.mesh = 0;
  node.name = name;
  m.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  std::ostringstream os;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, os, !binary, binary)) throw IoError(name + ": tinygltf could not write the scene");
  return os.str();
}

}  // namespace

std::string glb_bytes(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3d* normals, const std::string& name) {
  return gltf_bytes(mesh, uv, normals, true, name);
}

std::string gltf_text(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3d* normals, const std::string& name) {
  return gltf_bytes(mesh, uv, normals, false, name);
}

std::string ply_text(const TriMesh& mesh, const UvMap* uv) {
  const SplitMesh s = split_by_uv(mesh, uv);
  std::string out = "ply\nformat ascii 1.0\ncomment written by uvbrush\nelement vertex " + std::to_string(s.vertex.size()) +
                    "\nproperty double x\nproperty double y\nproperty double z\n";
  if (uv) out += "property double s\nproperty double t\n";
  out += "element face " + std::to_string(mesh.n_faces()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (size_t i = 0; i < s.vertex.size(); ++i) {
    const int v = s.vertex[i];
    out += format_double(mesh.V(v, 0)) + " " + format_double(mesh.V(v, 1)) + " " + format_double(mesh.V(v, 2));
    if (uv) out += s.uv[i] < 0 ? " 0 0" : " " + format_double(uv->uv(s.uv[i], 0)) + " " + format_double(uv->uv(s.uv[i], 1));
    out += "\n";
  }
  for (size_t f = 0; f < s.indices.size(); f += 3)
    out += "3 " + std::to_string(s.indices[f]) + " " + std::to_string(s.indices[f + 1]) + " " + std::to_string(s.indices[f + 2]) + "\n";
  return out;
}

std::vector<std::string> writable_mesh_formats() { return {"obj", "glb", "gltf", "ply"}; }

void check_writable_mesh_path(const std::string& path) {
  const std::string ext = mesh_format_of(path);
  const auto fmts = writable_mesh_formats();
  if (ext.empty() || std::find(fmts.begin(), fmts.end(), ext) != fmts.end()) return;
  std::string list;
  for (const std::string& f : fmts) list += (list.empty() ? "." : ", .") + f;
  throw InvalidOption(path + ": cannot write '." + ext + "' files (uvbrush writes " + list + ")");
}

void write_mesh(const std::string& path, const TriMesh& mesh, const UvMap* uv) {
  check_writable_mesh_path(path);
  const std::string ext = mesh_format_of(path);
  const std::string name = std::filesystem::path(path).stem().string();
  if (ext == "obj" || ext.empty()) return write_obj(path, mesh, uv);
  if (ext == "glb") return write_file_atomic(path, glb_bytes(mesh, uv, nullptr, name));
  if (ext == "gltf") return write_file_atomic(path, gltf_text(mesh, uv, nullptr, name));
  write_file_atomic(path, ply_text(mesh, uv));
}

}  // namespace uvbrush::io
