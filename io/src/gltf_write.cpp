// glTF 2.0 / GLB and PLY output of a mesh with its UV map. glTF goes through tinygltf (Debian's
// libtinygltf-dev); both split vertices where a UV seam gives one position several UVs.
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/geometry.h"

namespace uvbrush::io {
namespace {

/// With `keep_all`, output vertex v < #V is input vertex v (with the UV and normal of its first
/// corner; unreferenced vertices are kept), then one appended vertex per further distinct
/// (vertex, UV, normal) triple of the corners; without, vertices in order of first use over
/// `faces` only (one glTF mesh per object).
struct SplitMesh {
  std::vector<int> vertex;   ///< input vertex of each output vertex
  std::vector<int> uv;       ///< UV index of each output vertex (-1: none)
  std::vector<int> normal;   ///< normal index of each output vertex (-1: none)
  std::vector<std::uint32_t> indices;  ///< 3 per face
};

SplitMesh split_corners(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3i* F_normal, const std::vector<int>* faces,
                        bool keep_all) {
  if (uv && (uv->F_uv.rows() != mesh.F.rows())) throw InvalidInput("write: the UV map has another face count than the mesh");
  if (F_normal && F_normal->rows() != mesh.F.rows()) throw InvalidInput("write: the normals have another face count than the mesh");
  SplitMesh s;
  const int nv = mesh.n_vertices();
  if (keep_all) {
    s.vertex.resize(nv);
    s.uv.assign(nv, -1);
    s.normal.assign(nv, -1);
    for (int v = 0; v < nv; ++v) s.vertex[v] = v;
  }
  std::vector<char> claimed(keep_all ? static_cast<size_t>(nv) : 0, 0);
  std::map<std::tuple<int, int, int>, std::uint32_t> key_of;
  const int n_faces = faces ? static_cast<int>(faces->size()) : mesh.n_faces();
  s.indices.reserve(static_cast<size_t>(n_faces) * 3);
  for (int i = 0; i < n_faces; ++i) {
    const int f = faces ? (*faces)[i] : i;
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k), t = uv ? uv->F_uv(f, k) : -1, n = F_normal ? (*F_normal)(f, k) : -1;
      if (v < 0 || v >= nv || (uv && (t < 0 || t >= uv->uv.rows())))
        throw InvalidInput("write: face " + std::to_string(f) + " has an index out of range");
      if (keep_all && (!claimed[v] || (s.uv[v] == t && s.normal[v] == n))) {
        claimed[v] = 1;
        s.uv[v] = t, s.normal[v] = n;
        s.indices.push_back(static_cast<std::uint32_t>(v));
        continue;
      }
      const auto [it, fresh] = key_of.try_emplace({v, t, n}, static_cast<std::uint32_t>(s.vertex.size()));
      if (fresh) s.vertex.push_back(v), s.uv.push_back(t), s.normal.push_back(n);
      s.indices.push_back(it->second);
    }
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
                       const std::string& name, const MeshAttributes* at) {
  const bool corner_normals = at && at->F_normal.size() > 0;
  const Eigen::MatrixX3d vn = corner_normals ? Eigen::MatrixX3d() : normals ? *normals : vertex_normals(mesh);
  if (!corner_normals && vn.rows() != mesh.n_vertices()) throw InvalidInput("write: need one normal per vertex");
  // objects in order of first appearance; one in all without them
  std::vector<std::string> object_names;
  std::vector<std::vector<int>> object_faces;
  std::vector<int> face_material(static_cast<size_t>(mesh.n_faces()), -1);
  std::vector<std::string> materials;
  if (at && !at->face_run.empty()) {
    if (static_cast<int>(at->face_run.size()) != mesh.n_faces()) throw InvalidInput("write: the face runs do not match the faces");
    std::map<std::string, int> object_of, material_of;
    for (int f = 0; f < mesh.n_faces(); ++f) {
      const MeshAttributes::Run& r = at->runs.at(static_cast<size_t>(at->face_run[f]));
      const auto [it, fresh] = object_of.try_emplace(r.object, static_cast<int>(object_names.size()));
      if (fresh) object_names.push_back(r.object.empty() ? name : r.object), object_faces.emplace_back();
      object_faces[it->second].push_back(f);
      if (!r.material.empty()) {
        const auto [mt, mfresh] = material_of.try_emplace(r.material, static_cast<int>(materials.size()));
        if (mfresh) materials.push_back(r.material);
        face_material[f] = mt->second;
      }
    }
  }
  const bool one_object = object_faces.size() <= 1;
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "uvbrush";
  m.buffers.emplace_back();
  std::vector<unsigned char>& buf = m.buffers[0].data;
  for (const std::string& mat : materials) {
    tinygltf::Material gm;
    gm.name = mat;
    m.materials.push_back(gm);
  }
  tinygltf::Scene scene;
  const size_t n_objects = one_object ? 1 : object_faces.size();
  for (size_t o = 0; o < n_objects; ++o) {
    const std::vector<int>* faces = one_object ? nullptr : &object_faces[o];
    const SplitMesh s = split_corners(mesh, uv, corner_normals ? &at->F_normal : nullptr, faces, one_object);
    const size_t nv = s.vertex.size();
    std::vector<float> pos(nv * 3), nor(nv * 3), tex(uv ? nv * 2 : 0);
    std::vector<double> lo(3, 0), hi(3, 0);
    for (size_t i = 0; i < nv; ++i) {
      Eigen::RowVector3d n = corner_normals ? (s.normal[i] >= 0 ? Eigen::RowVector3d(at->normals.row(s.normal[i])) : Eigen::RowVector3d(0, 0, 1))
                                            : Eigen::RowVector3d(vn.row(s.vertex[i]));
      if (n.norm() > 0) n.normalize();  // glTF wants unit normals
      else n = Eigen::RowVector3d(0, 0, 1);
      for (int c = 0; c < 3; ++c) {
        pos[i * 3 + c] = static_cast<float>(mesh.V(s.vertex[i], c));
        nor[i * 3 + c] = static_cast<float>(n(c));
        lo[c] = i ? std::min(lo[c], double(pos[i * 3 + c])) : pos[i * 3 + c];
        hi[c] = i ? std::max(hi[c], double(pos[i * 3 + c])) : pos[i * 3 + c];
      }
      if (uv) {  // glTF's texture origin is the top-left: t = 1 - v
        tex[i * 2] = s.uv[i] < 0 ? 0.f : static_cast<float>(uv->uv(s.uv[i], 0));
        tex[i * 2 + 1] = s.uv[i] < 0 ? 1.f : static_cast<float>(1.0 - uv->uv(s.uv[i], 1));
      }
    }
    tinygltf::Mesh gm;
    gm.name = one_object ? (object_names.empty() ? name : object_names[0]) : object_names[o];
    // one primitive per material (glTF binds a material per primitive)
    std::map<int, std::vector<std::uint32_t>> by_material;
    const int n_faces = faces ? static_cast<int>(faces->size()) : mesh.n_faces();
    for (int i = 0; i < n_faces; ++i) {
      const int f = faces ? (*faces)[i] : i;
      auto& idx = by_material[face_material[f]];
      idx.insert(idx.end(), s.indices.begin() + 3 * i, s.indices.begin() + 3 * i + 3);
    }
    size_t at_pos = append_bytes(buf, pos);
    const int a_pos = add_accessor(m, at_pos, pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                   TINYGLTF_TYPE_VEC3, nv, lo, hi);
    at_pos = append_bytes(buf, nor);
    const int a_nor = add_accessor(m, at_pos, nor.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                   TINYGLTF_TYPE_VEC3, nv);
    int a_tex = -1;
    if (uv) {
      at_pos = append_bytes(buf, tex);
      a_tex = add_accessor(m, at_pos, tex.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER, TINYGLTF_COMPONENT_TYPE_FLOAT,
                           TINYGLTF_TYPE_VEC2, nv);
    }
    for (const auto& [material, idx] : by_material) {
      tinygltf::Primitive prim;
      prim.mode = TINYGLTF_MODE_TRIANGLES;
      prim.attributes["POSITION"] = a_pos;
      prim.attributes["NORMAL"] = a_nor;
      if (uv) prim.attributes["TEXCOORD_0"] = a_tex;
      prim.material = material;
      at_pos = append_bytes(buf, idx);
      prim.indices = add_accessor(m, at_pos, idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                                  TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size());
      gm.primitives.push_back(prim);
    }
    m.meshes.push_back(gm);
    tinygltf::Node node;
    node.mesh = static_cast<int>(m.meshes.size()) - 1;
    node.name = gm.name;
    m.nodes.push_back(node);
    scene.nodes.push_back(static_cast<int>(m.nodes.size()) - 1);
  }
  while (buf.size() % 4) buf.push_back(0);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  std::ostringstream os;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, os, !binary, binary)) throw IoError(name + ": tinygltf could not write the scene");
  return os.str();
}

}  // namespace

std::string glb_bytes(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3d* normals, const std::string& name,
                      const MeshAttributes* at) {
  return gltf_bytes(mesh, uv, normals, true, name, at);
}

std::string gltf_text(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3d* normals, const std::string& name,
                      const MeshAttributes* at) {
  return gltf_bytes(mesh, uv, normals, false, name, at);
}

std::string ply_text(const TriMesh& mesh, const UvMap* uv, const MeshAttributes* at) {
  const bool normals = at && at->F_normal.size() > 0;
  const SplitMesh s = split_corners(mesh, uv, normals ? &at->F_normal : nullptr, nullptr, true);
  std::string out = "ply\nformat ascii 1.0\ncomment written by uvbrush\nelement vertex " + std::to_string(s.vertex.size()) +
                    "\nproperty double x\nproperty double y\nproperty double z\n";
  if (uv) out += "property double s\nproperty double t\n";
  if (normals) out += "property double nx\nproperty double ny\nproperty double nz\n";
  out += "element face " + std::to_string(mesh.n_faces()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (size_t i = 0; i < s.vertex.size(); ++i) {
    const int v = s.vertex[i];
    out += format_double(mesh.V(v, 0)) + " " + format_double(mesh.V(v, 1)) + " " + format_double(mesh.V(v, 2));
    if (uv) out += s.uv[i] < 0 ? " 0 0" : " " + format_double(uv->uv(s.uv[i], 0)) + " " + format_double(uv->uv(s.uv[i], 1));
    if (normals) {
      const Eigen::RowVector3d n = s.normal[i] >= 0 ? Eigen::RowVector3d(at->normals.row(s.normal[i])) : Eigen::RowVector3d(0, 0, 1);
      out += " " + format_double(n(0)) + " " + format_double(n(1)) + " " + format_double(n(2));
    }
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

std::string mesh_bytes(const std::string& format, const TriMesh& mesh, const UvMap* uv, const MeshAttributes* at,
                       const std::string& name) {
  if (format == "obj" || format.empty()) return obj_text(mesh, uv, at);
  if (format == "glb") return glb_bytes(mesh, uv, nullptr, name, at);
  if (format == "gltf") return gltf_text(mesh, uv, nullptr, name, at);
  if (format == "ply") return ply_text(mesh, uv, at);
  check_writable_mesh_path("x." + format);
  throw InvalidOption("cannot write '" + format + "' files");
}

void write_mesh(const std::string& path, const TriMesh& mesh, const UvMap* uv, const MeshAttributes* at) {
  check_writable_mesh_path(path);
  write_file_atomic(path, mesh_bytes(mesh_format_of(path), mesh, uv, at, std::filesystem::path(path).stem().string()));
}

}  // namespace uvbrush::io
