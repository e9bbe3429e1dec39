#include "frames.h"

#include <cmath>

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
void add_uv_arrays(Frame& frame, const TriMesh& mesh, const UvMap& uv) {
  std::vector<float> c(static_cast<std::size_t>(uv.F_uv.rows()) * 6);
  for (int f = 0; f < uv.F_uv.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 2; ++d)
        c[6 * static_cast<std::size_t>(f) + 2 * k + d] =
            static_cast<float>(uv.uv(uv.F_uv(f, k), d));
  frame.f32("uv", c);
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

}  // namespace uvbrush::server::detail
