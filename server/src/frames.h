#pragma once

// Internal: binary frames of the API. "UVBF", u32 header length, the JSON header padded with
// spaces to 4 bytes, then the arrays of header.arrays ({name, type f32|u32|i32, count}) one after
// the other, little-endian, 4-aligned.

#include <cstdint>
#include <string>
#include <vector>

#include "request.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/uv_map.h"

namespace uvbrush::server::detail {

class Frame {
 public:
  explicit Frame(json header = json::object()) : header_(std::move(header)) {
    header_["arrays"] = json::array();
  }
  void f32(const std::string& name, const std::vector<float>& a) {
    add(name, "f32", a.data(), a.size());
  }
  void u32(const std::string& name, const std::vector<std::uint32_t>& a) {
    add(name, "u32", a.data(), a.size());
  }
  void i32(const std::string& name, const std::vector<std::int32_t>& a) {
    add(name, "i32", a.data(), a.size());
  }
  void set(const std::string& key, json value) { header_[key] = std::move(value); }
  ApiResponse response() const {
    std::string head = dump(header_);
    head.resize((head.size() + 3) / 4 * 4, ' ');
    std::string out = "UVBF";
    const std::uint32_t n = static_cast<std::uint32_t>(head.size());
    out.append(reinterpret_cast<const char*>(&n), 4);
    out += head;
    out += data_;
    ApiResponse r;
    r.content_type = "application/octet-stream";
    r.body = std::move(out);
    return r;
  }

 private:
  void add(const std::string& name, const char* type, const void* p, std::size_t count) {
    header_["arrays"].push_back({{"name", name}, {"type", type}, {"count", count}});
    data_.append(static_cast<const char*>(p), count * 4);
  }
  json header_;
  std::string data_;
};

std::vector<float> positions_f32(const TriMesh& m);
std::vector<std::uint32_t> faces_u32(const TriMesh& m);
/// Per-corner UVs (6 per face) and normalised per-face L2 stretch (1 = the mesh's ideal).
void add_uv_arrays(Frame& frame, const TriMesh& mesh, const UvMap& uv, bool colours = true);
/// The map's UV faces ("uv_faces", 3 wedge ids per face): with them a client expands a compact map.
void add_uv_faces(Frame& frame, const UvMap& uv);
/// The wedge UVs only ("wedge_uv", 2 per wedge): a map whose UV faces the client has.
void add_wedge_uv(Frame& frame, const UvMap& uv);
/// The seams of a map: seam_sides (face, corner of each side), seam_path (the cut-path of each).
void add_seam_arrays(Frame& frame, const TriMesh& mesh, const UvMap& uv);

}  // namespace uvbrush::server::detail
