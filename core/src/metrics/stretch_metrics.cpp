#include "uvbrush/metrics/stretch_metrics.h"

#include <array>
#include <cmath>
#include <vector>
#include <limits>
#include <string>

#include "uvbrush/errors.h"

namespace uvbrush {
namespace {

void check_shapes(const TriMesh& mesh, const UvMap& uv, const char* where) {
  require(uv.F_uv.rows() == mesh.F.rows(), where,
          "UV faces (" + std::to_string(uv.F_uv.rows()) + ") and mesh faces (" +
              std::to_string(mesh.F.rows()) + ") differ in number");
  for (Eigen::Index f = 0; f < uv.F_uv.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (uv.F_uv(f, k) < 0 || uv.F_uv(f, k) >= uv.uv.rows())
        throw InvalidInput(std::string(where) + ": face " + std::to_string(f) + " has UV index out of range");
}

struct Jacobian {
  double a, b, c, A3, A2;
};

Jacobian jacobian(const TriMesh& mesh, const UvMap& uv, Eigen::Index f) {
  const Eigen::Vector3d q1 = mesh.V.row(mesh.F(f, 0)), q2 = mesh.V.row(mesh.F(f, 1)),
                        q3 = mesh.V.row(mesh.F(f, 2));
  const double s1 = uv.uv(uv.F_uv(f, 0), 0), t1 = uv.uv(uv.F_uv(f, 0), 1);
  const double s2 = uv.uv(uv.F_uv(f, 1), 0), t2 = uv.uv(uv.F_uv(f, 1), 1);
  const double s3 = uv.uv(uv.F_uv(f, 2), 0), t3 = uv.uv(uv.F_uv(f, 2), 1);
  const double A2 = ((s2 - s1) * (t3 - t1) - (s3 - s1) * (t2 - t1)) / 2;
  const double A3 = 0.5 * (q2 - q1).cross(q3 - q1).norm();
  if (A2 == 0) return {0, 0, 0, A3, 0};
  const Eigen::Vector3d Ss = (q1 * (t2 - t3) + q2 * (t3 - t1) + q3 * (t1 - t2)) / (2 * A2);
  const Eigen::Vector3d St = (q1 * (s3 - s2) + q2 * (s1 - s3) + q3 * (s2 - s1)) / (2 * A2);
  return {Ss.dot(Ss), Ss.dot(St), St.dot(St), A3, A2};
}

void singular_values(double a, double b, double c, double* G, double* g) {
  const double root = std::sqrt((a - c) * (a - c) + 4 * b * b);
  *G = std::sqrt(std::max(0.0, ((a + c) + root) / 2));
  *g = std::sqrt(std::max(0.0, ((a + c) - root) / 2));
}

double angle(const Eigen::Vector3d& e1, const Eigen::Vector3d& e2) {
  return std::atan2(e1.cross(e2).norm(), e1.dot(e2));
}

}  // namespace

FaceStretch face_stretch(const TriMesh& mesh, const UvMap& uv) {
  check_shapes(mesh, uv, "face_stretch");
  const Eigen::Index nf = mesh.F.rows();
  FaceStretch s;
  s.area_3d.resize(nf);
  s.area_uv.resize(nf);
  s.sigma_max.resize(nf);
  s.sigma_min.resize(nf);
  s.l2.resize(nf);
  const double inf = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Jacobian J = jacobian(mesh, uv, f);
    s.area_3d(f) = J.A3;
    s.area_uv(f) = J.A2;
    if (J.A2 == 0) {
      s.sigma_max(f) = s.sigma_min(f) = s.l2(f) = inf;
      continue;
    }
    singular_values(J.a, J.b, J.c, &s.sigma_max(f), &s.sigma_min(f));
    s.l2(f) = std::sqrt((J.a + J.c) / 2);
  }
  return s;
}

UvMetrics uv_metrics(const TriMesh& mesh, const UvMap& uv) {
  const FaceStretch s = face_stretch(mesh, uv);
  const Eigen::Index nf = mesh.F.rows();
  UvMetrics m;
  m.faces = static_cast<int>(nf);
  if (nf == 0) return m;
  const double max_abs = s.area_uv.cwiseAbs().maxCoeff();
  const double eps = 1e-14 * max_abs;
  int n_pos = 0, n_neg = 0;
  std::vector<char> ok(nf, 0);
  for (Eigen::Index f = 0; f < nf; ++f) {
    if (!(std::abs(s.area_uv(f)) > eps) || !std::isfinite(s.l2(f))) {
      ++m.degenerate_uv;
      continue;
    }
    ok[f] = 1;
    (s.area_uv(f) > 0 ? n_pos : n_neg)++;
  }
  const int majority = n_pos >= n_neg ? 1 : -1;
  double sum_A3 = 0, sum_A2 = 0, sum_L2 = 0, max_G = 0, sum_mips = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    if (!ok[f]) continue;
    if ((s.area_uv(f) > 0 ? 1 : -1) != majority) ++m.flipped;
    sum_A3 += s.area_3d(f);
    sum_A2 += std::abs(s.area_uv(f));
    sum_L2 += s.area_3d(f) * s.l2(f) * s.l2(f);
    max_G = std::max(max_G, s.sigma_max(f));
    sum_mips += s.area_3d(f) * 0.5 * (s.sigma_max(f) / s.sigma_min(f) + s.sigma_min(f) / s.sigma_max(f));
  }
  if (sum_A3 <= 0) return m;
  const double scale = std::sqrt(sum_A2 / sum_A3);
  m.l2_stretch = std::sqrt(sum_L2 / sum_A3) * scale;
  m.linf_stretch = max_G * scale;
  m.mips = sum_mips / sum_A3;

  // Seed thesis distortion errors over the valid faces (per face edge, each edge twice).
  double sum_l3 = 0, sum_l2 = 0;
  std::vector<std::array<double, 6>> lengths(nf);
  for (Eigen::Index f = 0; f < nf; ++f) {
    if (!ok[f]) continue;
    for (int k = 0; k < 3; ++k) {
      const int a = k, b = (k + 1) % 3;
      lengths[f][k] = (mesh.V.row(mesh.F(f, a)) - mesh.V.row(mesh.F(f, b))).norm();
      lengths[f][3 + k] = (uv.uv.row(uv.F_uv(f, a)) - uv.uv.row(uv.F_uv(f, b))).norm();
      sum_l3 += lengths[f][k];
      sum_l2 += lengths[f][3 + k];
    }
  }
  double edge = 0, ang = 0, area = 0;
  int n_ok = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    if (!ok[f]) continue;
    ++n_ok;
    for (int k = 0; k < 3; ++k) {
      edge += std::abs(lengths[f][k] / sum_l3 - lengths[f][3 + k] / sum_l2);
      const Eigen::Vector3d p = mesh.V.row(mesh.F(f, k));
      const double t3 = angle(Eigen::Vector3d(mesh.V.row(mesh.F(f, (k + 1) % 3))) - p,
                              Eigen::Vector3d(mesh.V.row(mesh.F(f, (k + 2) % 3))) - p);
      const Eigen::Vector2d q = uv.uv.row(uv.F_uv(f, k));
      const Eigen::Vector2d e1 = Eigen::Vector2d(uv.uv.row(uv.F_uv(f, (k + 1) % 3))) - q;
      const Eigen::Vector2d e2 = Eigen::Vector2d(uv.uv.row(uv.F_uv(f, (k + 2) % 3))) - q;
      const double t2 = std::atan2(std::abs(e1.x() * e2.y() - e1.y() * e2.x()), e1.dot(e2));
      ang += std::abs(t3 - t2);
    }
    area += std::abs(s.area_3d(f) / sum_A3 - std::abs(s.area_uv(f)) / sum_A2);
  }
  m.edge_distortion = edge;
  m.angle_distortion = ang / (3.0 * n_ok);
  m.area_distortion = area;
  return m;
}

double l2_stretch(const TriMesh& mesh, const UvMap& uv) {
  double sum_A3 = 0, sum_A2 = 0, sum_L2 = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Jacobian J = jacobian(mesh, uv, f);
    if (!(J.A2 > 0)) return std::numeric_limits<double>::infinity();
    sum_A3 += J.A3;
    sum_A2 += J.A2;
    sum_L2 += J.A3 * (J.a + J.c) / 2;
  }
  return std::sqrt(sum_L2 / sum_A3) * std::sqrt(sum_A2 / sum_A3);
}

}  // namespace uvbrush
