#include "uvbrush/mesh/generate.h"

#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <vector>

#include "uvbrush/errors.h"

namespace uvbrush {
namespace {

TriMesh to_mesh(const std::vector<Eigen::Vector3d>& V, const std::vector<Eigen::Vector3i>& F) {
  TriMesh m;
  m.V.resize(static_cast<Eigen::Index>(V.size()), 3);
  m.F.resize(static_cast<Eigen::Index>(F.size()), 3);
  for (size_t i = 0; i < V.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = V[i];
  for (size_t i = 0; i < F.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = F[i];
  return m;
}

void check_n(int n, int lo, const char* where) {
  require(n >= lo && n <= 2000, where, "n must be in [" + std::to_string(lo) + ", 2000], got " + std::to_string(n));
}

}  // namespace

TriMesh generate_cube(int n) {
  check_n(n, 1, "generate_cube");
  // Vertices live on the integer lattice [0, n]^3; welding by lattice coordinate.
  std::map<std::array<int, 3>, int> index;
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> F;
  auto vid = [&](std::array<int, 3> p) {
    auto [it, inserted] = index.try_emplace(p, static_cast<int>(V.size()));
    if (inserted) V.emplace_back(2.0 * p[0] / n - 1, 2.0 * p[1] / n - 1, 2.0 * p[2] / n - 1);
    return it->second;
  };
  // For each face: the fixed axis, its value, and two in-plane axes ordered so that
  // (axis_u x axis_v) points outward.
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      int u = (axis + 1) % 3, v = (axis + 2) % 3;
      if (side == 0) std::swap(u, v);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          auto corner = [&](int di, int dj) {
            std::array<int, 3> p{};
            p[axis] = side * n;
            p[u] = i + di;
            p[v] = j + dj;
            return vid(p);
          };
          const int a = corner(0, 0), b = corner(1, 0), c = corner(1, 1), d = corner(0, 1);
          F.emplace_back(a, b, c);
          F.emplace_back(a, c, d);
        }
    }
  return to_mesh(V, F);
}

TriMesh generate_torus(int n) {
  check_n(n, 3, "generate_torus");
  const int m = std::max(3, n / 2);
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> F;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double a = 2 * std::numbers::pi * i / n, b = 2 * std::numbers::pi * j / m;
      V.emplace_back((1 + 0.35 * std::cos(b)) * std::cos(a), (1 + 0.35 * std::cos(b)) * std::sin(a),
                     0.35 * std::sin(b));
    }
  auto id = [&](int i, int j) { return (i % n) * m + (j % m); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      F.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      F.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return to_mesh(V, F);
}

TriMesh generate_sphere(int n) {
  check_n(n, 1, "generate_sphere");
  std::map<std::array<long long, 3>, int> index;
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> F;
  auto vid = [&](const Eigen::Vector3i& p) {  // p: lattice point with |x|+|y|+|z| = n
    auto [it, inserted] = index.try_emplace({p(0), p(1), p(2)}, static_cast<int>(V.size()));
    if (inserted) V.push_back(p.cast<double>().normalized());
    return it->second;
  };
  for (int sx : {1, -1})
    for (int sy : {1, -1})
      for (int sz : {1, -1}) {
        const Eigen::Vector3i ex(sx, 0, 0), ey(0, sy, 0), ez(0, 0, sz);
        const bool flip = sx * sy * sz < 0;
        // Octant face spanned by n*ex, n*ey, n*ez, subdivided into n^2 triangles.
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n - i; ++j) {
            auto P = [&](int a, int b) { return Eigen::Vector3i(a * ex + b * ey + (n - a - b) * ez); };
            Eigen::Vector3i t(vid(P(i, j)), vid(P(i + 1, j)), vid(P(i, j + 1)));
            if (flip) std::swap(t(1), t(2));
            F.push_back(t);
            if (j < n - i - 1) {
              Eigen::Vector3i t2(vid(P(i + 1, j)), vid(P(i + 1, j + 1)), vid(P(i, j + 1)));
              if (flip) std::swap(t2(1), t2(2));
              F.push_back(t2);
            }
          }
      }
  return to_mesh(V, F);
}

TriMesh generate_grid(int n) {
  check_n(n, 1, "generate_grid");
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> F;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) V.emplace_back(double(i) / n, double(j) / n, 0.0);
  auto id = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      F.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      F.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return to_mesh(V, F);
}

TriMesh generate_holes(int genus, int n) {
  check_n(n, 1, "generate_holes");
  require(genus >= 1 && genus <= kMaxShapeGenus, "generate_holes",
          "genus must be in [1, " + std::to_string(kMaxShapeGenus) + "], got " + std::to_string(genus));
  // A slab one cell thick, (2g + 1) x 3 cells, with a hole at cells (2i + 1, 1): holes never touch,
  // even diagonally, so the boundary of the cells is a manifold surface of genus g.
  const int nx = 2 * genus + 1, ny = 3;
  auto solid = [&](int x, int y, int z) {
    if (x < 0 || y < 0 || z != 0 || x >= nx || y >= ny) return false;
    return !(y == 1 && x % 2 == 1);
  };
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> F;
  std::map<std::array<int, 3>, int> ids;
  auto vid = [&](const Eigen::Vector3i& p) {  // lattice point in 1/n cell units
    const auto [it, fresh] = ids.try_emplace({p(0), p(1), p(2)}, static_cast<int>(V.size()));
    if (fresh) V.emplace_back(p.cast<double>() / n);
    return it->second;
  };
  for (int x = 0; x < nx; ++x)
    for (int y = 0; y < ny; ++y) {
      if (!solid(x, y, 0)) continue;
      for (int axis = 0; axis < 3; ++axis)
        for (int side = 0; side < 2; ++side) {
          Eigen::Vector3i d = Eigen::Vector3i::Zero();
          d(axis) = side ? 1 : -1;
          if (solid(x + d(0), y + d(1), d(2))) continue;
          // The cell's face on that side: origin, two in-face directions ordered so that u x v = d.
          const int a = (axis + 1) % 3, b = (axis + 2) % 3;
          Eigen::Vector3i o(x * n, y * n, 0);
          if (side) o(axis) += n;
          Eigen::Vector3i eu = Eigen::Vector3i::Zero(), ev = Eigen::Vector3i::Zero();
          eu(a) = 1, ev(b) = 1;
          if (!side) std::swap(eu, ev);
          for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
              const int p00 = vid(o + i * eu + j * ev), p10 = vid(o + (i + 1) * eu + j * ev);
              const int p11 = vid(o + (i + 1) * eu + (j + 1) * ev), p01 = vid(o + i * eu + (j + 1) * ev);
              F.emplace_back(p00, p10, p11);
              F.emplace_back(p00, p11, p01);
            }
        }
    }
  return to_mesh(V, F);
}

TriMesh generate_shape(const std::string& shape, int n, int genus) {
  if (shape == "holes") return generate_holes(genus, n);
  if (shape == "cube") return generate_cube(n);
  if (shape == "torus") return generate_torus(n);
  if (shape == "sphere") return generate_sphere(n);
  if (shape == "grid") return generate_grid(n);
  throw InvalidInput("generate: unknown shape '" + shape + "' (expected cube, torus, sphere, grid or holes)");
}

TriMesh midpoint_subdivide(const TriMesh& m) {
  std::map<std::pair<int, int>, int> mid;
  std::vector<Eigen::RowVector3d> V;
  for (int v = 0; v < m.n_vertices(); ++v) V.push_back(m.V.row(v));
  auto midpoint = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    const auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    V.push_back(0.5 * (m.V.row(a) + m.V.row(b)));
    return mid[key] = static_cast<int>(V.size()) - 1;
  };
  TriMesh out;
  out.F.resize(4 * m.n_faces(), 3);
  for (int f = 0; f < m.n_faces(); ++f) {
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.F.row(4 * f) << a, ab, ca;
    out.F.row(4 * f + 1) << ab, b, bc;
    out.F.row(4 * f + 2) << ca, bc, c;
    out.F.row(4 * f + 3) << ab, bc, ca;
  }
  out.V.resize(static_cast<Eigen::Index>(V.size()), 3);
  for (size_t i = 0; i < V.size(); ++i) out.V.row(static_cast<Eigen::Index>(i)) = V[i];
  return out;
}


}  // namespace uvbrush
