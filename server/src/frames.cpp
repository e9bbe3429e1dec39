#include "frames.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "uvbrush/metrics/stretch_metrics.h"

namespace uvbrush::server::detail {

std::vector<float> positions_f32(const TriMesh& m) {
  std::vector<float> p(static_cast<std::size_t>(m.n_vertices()) * 3);
  for (int v = 0; v < m.n_vertices(); ++v)
    for (int c = 0; c < 3; ++c)
      p[3 * static_cast<std::size_t>(v) + c] = static_cast<float>(m.V(v, c));
  return p;
}

std::vector<std::uint32_t> faces_u32(const TriMesh& m) {
  std::vector<std::uint32_t> f(static_cast<std::size_t>(m.n_faces()) * 3);
  for (int i = 0; i < m.n_faces(); ++i)
    for (int c = 0; c < 3; ++c)
      f[3 * static_cast<std::size_t>(i) + c] = static_cast<std::uint32_t>(m.F(i, c));
  return f;
}

// Per-corner UVs (6 per face) and normalised per-face L2 stretch (1 = the mesh's ideal).
void add_uv_arrays(Frame& frame, const TriMesh& mesh, const UvMap& uv, bool colours) {
  std::vector<float> c(static_cast<std::size_t>(uv.F_uv.rows()) * 6);
  for (int f = 0; f < uv.F_uv.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 2; ++d)
        c[6 * static_cast<std::size_t>(f) + 2 * k + d] =
            static_cast<float>(uv.uv(uv.F_uv(f, k), d));
  frame.f32("uv", c);
  if (!colours) return;  // the live preview's views need no stretch or density colouring
  const FaceStretch fs = face_stretch(mesh, uv);
  const double a3 = fs.area_3d.sum(), a2 = std::abs(fs.area_uv.sum());
  const double norm = a3 > 0 ? std::sqrt(a2 / a3) : 1;
  std::vector<float> s(static_cast<std::size_t>(fs.l2.size()));
  for (Eigen::Index f = 0; f < fs.l2.size(); ++f)
    s[static_cast<std::size_t>(f)] =
        fs.area_uv(f) > 0 ? static_cast<float>(fs.l2(f) * norm) : -1.0f;  // -1: flipped
  frame.f32("stretch", s);
  // Texel density: the face's share of the UV area over its share of the surface area (1 =
  // the mean sampling rate; the metrics' R_a density is the same ratio over a region).
  std::vector<float> density(static_cast<std::size_t>(fs.l2.size()));
  for (Eigen::Index f = 0; f < fs.l2.size(); ++f)
    density[static_cast<std::size_t>(f)] =
        a2 > 0 && fs.area_3d(f) > 0 ? static_cast<float>((fs.area_uv(f) / a2) / (fs.area_3d(f) / a3)) : 0.0f;
  frame.f32("density", density);
}

void add_uv_faces(Frame& frame, const UvMap& uv) {
  std::vector<std::uint32_t> f(static_cast<std::size_t>(uv.F_uv.rows()) * 3);
  for (int i = 0; i < uv.F_uv.rows(); ++i)
    for (int k = 0; k < 3; ++k) f[3 * static_cast<std::size_t>(i) + k] = static_cast<std::uint32_t>(uv.F_uv(i, k));
  frame.u32("uv_faces", f);
}

void add_wedge_uv(Frame& frame, const UvMap& uv) {
  std::vector<float> w(static_cast<std::size_t>(uv.uv.rows()) * 2);
  for (Eigen::Index i = 0; i < uv.uv.rows(); ++i)
    for (int d = 0; d < 2; ++d) w[2 * static_cast<std::size_t>(i) + d] = static_cast<float>(uv.uv(i, d));
  frame.f32("wedge_uv", w);
}

// The chart boundary: every edge whose two faces do not share its UV corners (a cut edge, seen
// from both sides: its mates) or that has one face (the input's boundary). "seam_sides": per
// edge, face and corner of its first side, then of its mate (-1, -1 on the input's boundary);
// the edge runs from that corner to the next. "seam_path": per edge, the cut-path it lies on (a
// chain between seam vertices of degree != 2; -1 on the input's boundary), so that both mates
// of a path can be drawn in one colour.
void add_seam_arrays(Frame& frame, const TriMesh& mesh, const UvMap& uv) {
  const int nf = mesh.n_faces();
  std::unordered_map<std::uint64_t, int> first;  // (min, max) vertex pair -> corner 3 f + k
  first.reserve(static_cast<std::size_t>(nf) * 2);
  auto key = [](int a, int b) {
    return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint32_t>(std::max(a, b));
  };
  std::vector<std::int32_t> mate(static_cast<std::size_t>(nf) * 3, -1);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const auto [it, fresh] = first.emplace(key(mesh.F(f, k), mesh.F(f, (k + 1) % 3)), 3 * f + k);
      if (!fresh) mate[3 * static_cast<std::size_t>(f) + k] = it->second, mate[static_cast<std::size_t>(it->second)] = 3 * f + k;
    }
  std::vector<std::int32_t> sides;
  std::vector<std::array<int, 2>> ends;
  for (int c = 0; c < 3 * nf; ++c) {
    const int f = c / 3, k = c % 3, m = mate[static_cast<std::size_t>(c)];
    if (m >= 0 && m < c) continue;  // each edge once
    bool seam = m < 0;
    if (!seam) {
      const int g = m / 3, j = m % 3;  // g runs the edge backwards
      seam = uv.F_uv(f, k) != uv.F_uv(g, (j + 1) % 3) || uv.F_uv(f, (k + 1) % 3) != uv.F_uv(g, j);
    }
    if (!seam) continue;
    sides.insert(sides.end(), {f, k, m < 0 ? -1 : m / 3, m < 0 ? -1 : m % 3});
    ends.push_back({mesh.F(f, k), mesh.F(f, (k + 1) % 3)});
  }
  // Cut-paths: chains of cut edges through vertices of cut-degree 2.
  const int ns = static_cast<int>(ends.size());
  std::unordered_map<int, std::vector<int>> at;
  for (int e = 0; e < ns; ++e)
    if (sides[4 * static_cast<std::size_t>(e) + 2] >= 0) at[ends[e][0]].push_back(e), at[ends[e][1]].push_back(e);
  std::vector<std::int32_t> path(static_cast<std::size_t>(ns), -1);
  int paths = 0;
  auto walk = [&](int v, int e) {
    for (;;) {
      path[static_cast<std::size_t>(e)] = paths;
      const int w = ends[e][0] == v ? ends[e][1] : ends[e][0];
      const auto& next = at[w];
      if (next.size() != 2) return;
      const int n = next[0] == e ? next[1] : next[0];
      if (path[static_cast<std::size_t>(n)] >= 0) return;
      v = w, e = n;
    }
  };
  for (auto& [v, es] : at)
    if (es.size() != 2)
      for (int e : es)
        if (path[static_cast<std::size_t>(e)] < 0) walk(v, e), ++paths;
  for (int e = 0; e < ns; ++e)  // closed loops without a node
    if (path[static_cast<std::size_t>(e)] < 0 && sides[4 * static_cast<std::size_t>(e) + 2] >= 0) walk(ends[e][0], e), ++paths;
  frame.i32("seam_sides", sides);
  frame.i32("seam_path", path);
}

}  // namespace uvbrush::server::detail
