#pragma once

#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/uv_map.h"

#include <optional>
#include <string>
#include <vector>

namespace uvbrush::io {

/// What an asset carries besides positions, faces and UVs, read to be written back with a map:
/// normals per corner, and the OBJ statements (or glTF nodes / materials) in effect per face.
struct MeshAttributes {
  Eigen::MatrixX3d normals;        ///< #N unit normals (OBJ vn, glTF NORMAL, PLY nx ny nz)
  Eigen::MatrixX3i F_normal;       ///< #F by 3 indices into normals, -1 where a corner has none; empty: no normals
  /// The object (OBJ o, glTF node), group (g), material (usemtl, glTF material) and smoothing
  /// group (s) of a face: faces use runs[face_run[f]].
  struct Run {
    std::string object, group, material, smoothing;
    bool operator==(const Run&) const = default;
  };
  std::vector<Run> runs;
  std::vector<int> face_run;       ///< #F; empty when the file names none
  std::vector<std::string> mtllib; ///< OBJ mtllib statements, verbatim (after the keyword)
  bool empty() const { return F_normal.size() == 0 && face_run.empty() && mtllib.empty(); }
};

/// A mesh as read from a file, with what the reader did to it.
struct LoadedMesh {
  TriMesh mesh;
  std::optional<UvMap> uv;      ///< per-corner UVs when every face has them (OBJ vt, glTF TEXCOORD_0, PLY s t / u v)
  MeshAttributes attributes;    ///< normals, objects, groups, materials (for writing the asset back)
  std::string format;           ///< "obj", "off", "ply", "stl", "gltf", "glb"
  int welded_vertices = 0;      ///< vertices whose faces now use an earlier one at the same position (their rows stay, unreferenced)
  int polygons_split = 0;       ///< polygons with more than 3 corners fan-triangulated
};

/// Reads OBJ, OFF and PLY (ascii, binary) with our own order-preserving readers (the output keeps
/// the file's vertex order), and STL (ascii, binary), glTF and GLB through Assimp. Vertices at
/// bitwise-identical positions along open edges are welded: their faces use the first
/// occurrence, and every vertex row stays where the file has it (unreferenced when welded). Throws IoError naming the
/// problem: missing/empty/unreadable file, unknown format, syntax errors with the line, NaN/Inf
/// coordinates, out-of-range indices, faces with fewer than 3 corners, no faces.
LoadedMesh load_mesh(const std::string& path);

/// A mesh file's bytes already in memory (an upload); the format is taken from `name`'s extension
/// (obj, off, ply, stl, glb). Same rules as load_mesh().
LoadedMesh load_mesh_bytes(const std::string& bytes, const std::string& name);

/// Parses an OBJ from memory (`name` is used in messages). Same rules as load_mesh().
LoadedMesh parse_obj(const std::string& text, const std::string& name = "<obj>");
/// Parses an OFF from memory.
LoadedMesh parse_off(const std::string& text, const std::string& name = "<off>");

/// Parses a PLY (ascii, binary little or big endian) with our own reader: vertex x, y, z and the
/// face vertex_indices list; other elements and properties are skipped. Same rules as load_mesh().
LoadedMesh parse_ply(const std::string& bytes, const std::string& name = "<ply>");

/// Parses STL or GLB bytes through Assimp (`ext` = "stl", "glb"). Same rules as load_mesh().
LoadedMesh parse_with_assimp(const std::string& bytes, const std::string& ext, const std::string& name = "<memory>");

/// Shortest round-trip decimal form of a double (std::to_chars).
std::string format_double(double x);

/// The number of faces a mesh file's bytes announce, found without parsing it: OFF and PLY
/// headers, a binary STL's count, OBJ `f` lines (a polygon counts once, so the triangles may be
/// more). -1 when the format does not say (glTF, GLB, unreadable headers). Linear and allocation-free.
long announced_faces(const std::string& bytes, const std::string& name);

/// The bytes of a user's input file. Throws IoError, naming the problem, for a missing file, a
/// dangling link, a link loop, a directory, and anything that is not a regular file (a FIFO would
/// block forever, /dev/zero never ends).
std::string read_input_file(const std::string& path);

/// Writes `content` to `path` through a temporary file in the same folder and a rename, so the
/// destination is never half-written. Throws IoError.
void write_file_atomic(const std::string& path, const std::string& content);

/// Throws IoError when the folder of `path` does not exist, so long runs fail before working.
void require_output_folder(const std::string& path);

/// Installs SIGINT / SIGTERM handlers that delete the temporary file of a write in progress and
/// exit with 130 / 143, so an interrupted run leaves no partial output (CLI and server mains).
void install_interrupt_cleanup();

/// The attributes of an input for a mesh derived from it (a map's mesh: the input's faces,
/// repaired, then faces that vertex insertion appended): `input_face` gives each face's input
/// face, `input_vertex` each vertex's input vertex (-1 for a new one: a chord midpoint). A corner
/// takes the normal of its input face's corner at the same input vertex, or else the mean of that
/// face's corner normals.
MeshAttributes attributes_for(const MeshAttributes& input, const TriMesh& input_mesh, const TriMesh& mesh,
                              const std::vector<int>& input_face, const std::vector<int>& input_vertex);

/// OBJ text: `v` lines, `vt` lines and `f v/vt` faces when `uv` is given, else `f v`; with
/// `attributes`, also `mtllib`, `vn` (f v/vt/vn), and `o` / `g` / `usemtl` / `s` where they change.
std::string obj_text(const TriMesh& mesh, const UvMap* uv, const MeshAttributes* attributes = nullptr);
/// Writes OBJ atomically.
void write_obj(const std::string& path, const TriMesh& mesh, const UvMap* uv = nullptr);
/// The lower-case extension of `path` without the dot ("" when none): the format it names.
std::string mesh_format_of(const std::string& path);
/// The extensions write_mesh() takes: obj, glb, gltf, ply.
std::vector<std::string> writable_mesh_formats();
/// Writes the mesh (and its per-corner UVs when given) in the format its extension names: OBJ
/// (obj_text), GLB / glTF 2.0 (tinygltf: POSITION, NORMAL, TEXCOORD_0 with t = 1 - v, uint32
/// indices, one mesh node; the .gltf embeds its buffer) or ASCII PLY with per-vertex s, t. glTF and
/// PLY split a vertex wherever the UV map gives it several UVs (the first #V vertices are the
/// mesh's, in order). A path without extension is OBJ. Atomic. Throws InvalidOption for an
/// extension it cannot write (never a silent OBJ).
void write_mesh(const std::string& path, const TriMesh& mesh, const UvMap* uv = nullptr,
                const MeshAttributes* attributes = nullptr);
/// The bytes write_mesh() writes for `format` (obj, glb, gltf, ply); `name` names the glTF mesh.
std::string mesh_bytes(const std::string& format, const TriMesh& mesh, const UvMap* uv = nullptr,
                       const MeshAttributes* attributes = nullptr, const std::string& name = "mesh");
/// Throws the InvalidOption of write_mesh() now, before a long computation.
void check_writable_mesh_path(const std::string& path);
/// The bytes write_mesh() writes for .glb / .gltf / .ply (`normals`: one per vertex, or null for
/// area-weighted vertex normals).
/// glTF: one mesh and node per object of `attributes` (one in all without objects), normals per
/// corner from `attributes` or else `normals` (per vertex) or else area-weighted vertex normals.
std::string glb_bytes(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3d* normals = nullptr,
                      const std::string& name = "mesh", const MeshAttributes* attributes = nullptr);
std::string gltf_text(const TriMesh& mesh, const UvMap* uv, const Eigen::MatrixX3d* normals = nullptr,
                      const std::string& name = "mesh", const MeshAttributes* attributes = nullptr);
/// PLY: x y z, s t (with a map), nx ny nz (with normals in `attributes`).
std::string ply_text(const TriMesh& mesh, const UvMap* uv, const MeshAttributes* attributes = nullptr);
/// ASCII PLY with one RGB colour per face (#F by 3, 0..255), written atomically.
void write_ply_face_colors(const std::string& path, const TriMesh& mesh, const Eigen::MatrixX3i& colors);

}  // namespace uvbrush::io
