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

TriMesh generate_shape(const std::string& shape, int n) {
  if (shape == "cube") return generate_cube(n);
  if (shape == "torus") return generate_torus(n);
  if (shape == "sphere") return generate_sphere(n);
  if (shape == "grid") return generate_grid(n);
  throw InvalidInput("generate: unknown shape '" + shape + "' (expected cube, torus, sphere or grid)");
}

}  // namespace uvbrush
