#include "uvbrush/io/render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "uvbrush/metrics/stretch_metrics.h"

namespace uvbrush::io {
namespace {

void put(Image& im, int x, int y, int r, int g, int b) {
  if (x < 0 || y < 0 || x >= im.width || y >= im.height) return;
  std::uint8_t* p = im.at(x, y);
  p[0] = static_cast<std::uint8_t>(std::clamp(r, 0, 255));
  p[1] = static_cast<std::uint8_t>(std::clamp(g, 0, 255));
  p[2] = static_cast<std::uint8_t>(std::clamp(b, 0, 255));
}

// Rasterises one screen triangle; calls shade(x, y, l0, l1, l2, edge_px) for covered pixels.
template <typename Shade>
void raster(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, int w, int h, Shade shade) {
  const double area = (b - a).x() * (c - a).y() - (c - a).x() * (b - a).y();
  if (!(std::abs(area) > 1e-12)) return;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
  const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d q(x + 0.5, y + 0.5);
      const double l0 = ((b - q).x() * (c - q).y() - (c - q).x() * (b - q).y()) / area;
      const double l1 = ((c - q).x() * (a - q).y() - (a - q).x() * (c - q).y()) / area;
      const double l2 = 1 - l0 - l1;
      if (l0 < 0 || l1 < 0 || l2 < 0) continue;
      // distance to the nearest edge in pixels: l_i * (2 area / |opposite edge|)
      const double A2 = std::abs(area);
      const double edge_px = std::min({l0 * A2 / la, l1 * A2 / lb, l2 * A2 / lc});
      shade(x, y, l0, l1, l2, edge_px);
    }
}

}  // namespace

Eigen::MatrixX3i region_colors(const std::vector<Region>& labels) {
  Eigen::MatrixX3i c(static_cast<Eigen::Index>(labels.size()), 3);
  for (size_t f = 0; f < labels.size(); ++f) {
    const auto i = static_cast<Eigen::Index>(f);
    if (labels[f] == Region::Adjust) c.row(i) << 60, 190, 75;
    else if (labels[f] == Region::Fixed) c.row(i) << 240, 210, 40;
    else c.row(i) << 215, 215, 215;
  }
  return c;
}

Eigen::MatrixX3i stretch_colors(const TriMesh& mesh, const UvMap& uv) {
  const FaceStretch s = face_stretch(mesh, uv);
  const double scale = std::sqrt(s.area_uv.cwiseAbs().sum() / s.area_3d.sum());
  Eigen::MatrixX3i c(mesh.n_faces(), 3);
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const double l = std::isfinite(s.l2(f)) ? s.l2(f) * scale : 1e9;
    const double t = std::log2(std::max(l, 1e-9));
    if (t >= 0) {
      const double k = std::min(1.0, t / 2);
      c.row(f) << 255, static_cast<int>(255 * (1 - k)), static_cast<int>(255 * (1 - k));
    } else {
      const double k = std::min(1.0, -t);
      c.row(f) << static_cast<int>(255 * (1 - k)), static_cast<int>(255 * (1 - 0.6 * k)), 255;
    }
  }
  return c;
}

Image render_uv_layout(const UvMap& uv, const Eigen::MatrixX3i& rgb, int size, bool edges) {
  Image im(size, size, 255);
  const double m = 0.03 * size, s = size - 2 * m;
  auto scr = [&](int t) { return Eigen::Vector2d(m + uv.uv(t, 0) * s, size - (m + uv.uv(t, 1) * s)); };
  // the unit square's outline
  for (int i = 0; i <= static_cast<int>(s); ++i) {
    const int a = static_cast<int>(m + i), lo = static_cast<int>(m), hi = static_cast<int>(m + s);
    put(im, a, size - lo, 120, 120, 120), put(im, a, size - hi, 120, 120, 120);
    put(im, lo, size - a, 120, 120, 120), put(im, hi, size - a, 120, 120, 120);
  }
  for (Eigen::Index f = 0; f < uv.F_uv.rows(); ++f) {
    const int r = rgb(f, 0), g = rgb(f, 1), b = rgb(f, 2);
    raster(scr(uv.F_uv(f, 0)), scr(uv.F_uv(f, 1)), scr(uv.F_uv(f, 2)), size, size,
           [&](int x, int y, double, double, double, double e) {
             if (edges && e < 0.5) put(im, x, y, r / 3, g / 3, b / 3);
             else put(im, x, y, r, g, b);
           });
  }
  return im;
}

Image render_mesh(const TriMesh& mesh, const SurfaceStyle& st, int width, int height, const Eigen::Vector3d& view_dir) {
  Image im(width, height, 255);
  const Eigen::Vector3d d = view_dir.normalized();
  Eigen::Vector3d up(0, 1, 0);
  if (std::abs(d.dot(up)) > 0.95) up = Eigen::Vector3d(0, 0, 1);
  const Eigen::Vector3d right = d.cross(up).normalized(), top = right.cross(d);
  Eigen::MatrixX3d P(mesh.n_vertices(), 3);
  for (int v = 0; v < mesh.n_vertices(); ++v) {
    const Eigen::Vector3d p = mesh.V.row(v);
    P.row(v) << p.dot(right), p.dot(top), p.dot(d);
  }
  const Eigen::RowVector3d lo = P.colwise().minCoeff(), hi = P.colwise().maxCoeff();
  const double span = std::max(hi(0) - lo(0), hi(1) - lo(1)) * 1.08;
  const double sx = std::min(width, height) / std::max(span, 1e-300);
  const Eigen::Vector2d center((lo(0) + hi(0)) / 2, (lo(1) + hi(1)) / 2);
  auto scr = [&](int v) { return Eigen::Vector2d(width / 2.0 + (P(v, 0) - center.x()) * sx, height / 2.0 - (P(v, 1) - center.y()) * sx); };
  std::vector<double> depth(static_cast<size_t>(width) * height, std::numeric_limits<double>::infinity());
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const int i = mesh.F(f, 0), j = mesh.F(f, 1), k = mesh.F(f, 2);
    const Eigen::Vector3d n = (Eigen::Vector3d(mesh.V.row(j) - mesh.V.row(i))).cross(Eigen::Vector3d(mesh.V.row(k) - mesh.V.row(i)));
    const double nn = n.norm();
    if (!(nn > 0)) continue;
    const double light = 0.3 + 0.7 * std::abs(n.dot(d)) / nn;
    int base[3] = {225, 225, 225};
    if (st.face_rgb) base[0] = (*st.face_rgb)(f, 0), base[1] = (*st.face_rgb)(f, 1), base[2] = (*st.face_rgb)(f, 2);
    raster(scr(i), scr(j), scr(k), width, height, [&](int x, int y, double l0, double l1, double l2, double e) {
      const double z = l0 * P(i, 2) + l1 * P(j, 2) + l2 * P(k, 2);
      double& zb = depth[static_cast<size_t>(y) * width + x];
      if (z >= zb) return;
      zb = z;
      double r = base[0], g = base[1], b = base[2];
      if (st.checker_uv) {
        const UvMap& uv = *st.checker_uv;
        const double u = l0 * uv.uv(uv.F_uv(f, 0), 0) + l1 * uv.uv(uv.F_uv(f, 1), 0) + l2 * uv.uv(uv.F_uv(f, 2), 0);
        const double v = l0 * uv.uv(uv.F_uv(f, 0), 1) + l1 * uv.uv(uv.F_uv(f, 1), 1) + l2 * uv.uv(uv.F_uv(f, 2), 1);
        const bool dark = (static_cast<long>(std::floor(u * st.checks)) + static_cast<long>(std::floor(v * st.checks))) & 1;
        const double m = dark ? 0.25 : 1.0;
        r *= m, g *= m, b *= m;
      }
      if (st.wireframe && e < 0.6) r = g = b = 40 / light;
      put(im, x, y, static_cast<int>(r * light), static_cast<int>(g * light), static_cast<int>(b * light));
    });
  }
  return im;
}

Image side_by_side(const Image& a, const Image& b, int gap) {
  Image out(a.width + gap + b.width, std::max(a.height, b.height), 255);
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) std::copy_n(const_cast<Image&>(a).at(x, y), 3, out.at(x, y));
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x) std::copy_n(const_cast<Image&>(b).at(x, y), 3, out.at(a.width + gap + x, y));
  return out;
}

}  // namespace uvbrush::io
