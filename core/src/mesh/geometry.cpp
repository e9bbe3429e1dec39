#include "uvbrush/mesh/geometry.h"

#include <cmath>
#include <numbers>

namespace uvbrush {

Eigen::VectorXd face_areas(const TriMesh& mesh) {
  Eigen::VectorXd A(mesh.n_faces());
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    A(f) = 0.5 * (b - a).cross(c - a).norm();
  }
  return A;
}

Eigen::MatrixX3d face_normals(const TriMesh& mesh) {
  Eigen::MatrixX3d N(mesh.n_faces(), 3);
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    N.row(f) = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  return N;
}

Eigen::MatrixX3d corner_angles(const TriMesh& mesh) {
  Eigen::MatrixX3d T(mesh.n_faces(), 3);
  for (int f = 0; f < mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = mesh.V.row(mesh.F(f, k));
      const Eigen::Vector3d e1 = Eigen::Vector3d(mesh.V.row(mesh.F(f, (k + 1) % 3))) - p;
      const Eigen::Vector3d e2 = Eigen::Vector3d(mesh.V.row(mesh.F(f, (k + 2) % 3))) - p;
      // atan2 of |cross| and dot is accurate for small and near-pi angles alike.
      T(f, k) = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
    }
  return T;
}

Eigen::VectorXd angle_defect(const TriMesh& mesh, const Connectivity& conn) {
  const Eigen::MatrixX3d T = corner_angles(mesh);
  Eigen::VectorXd K = Eigen::VectorXd::Zero(mesh.n_vertices());
  for (int f = 0; f < mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) K(mesh.F(f, k)) -= T(f, k);
  for (int v = 0; v < mesh.n_vertices(); ++v) {
    if (conn.out_halfedge(v) < 0) continue;
    K(v) += conn.is_boundary_vertex(v) ? std::numbers::pi : 2 * std::numbers::pi;
  }
  return K;
}

Eigen::VectorXd dihedral_angles(const TriMesh& mesh, const Connectivity& conn) {
  const Eigen::MatrixX3d N = face_normals(mesh);
  Eigen::VectorXd D = Eigen::VectorXd::Zero(conn.n_edges());
  for (int e = 0; e < conn.n_edges(); ++e) {
    const int h = conn.edge_halfedge(e), o = conn.opposite(h);
    if (o < 0) continue;
    const Eigen::Vector3d a = N.row(Connectivity::face(h)), b = N.row(Connectivity::face(o));
    D(e) = std::atan2(a.cross(b).norm(), a.dot(b));
  }
  return D;
}

std::vector<int> sharp_edges(const TriMesh& mesh, const Connectivity& conn, double threshold_rad) {
  const Eigen::VectorXd D = dihedral_angles(mesh, conn);
  std::vector<int> out;
  for (int e = 0; e < conn.n_edges(); ++e)
    if (D(e) > threshold_rad) out.push_back(e);
  return out;
}

double bbox_diagonal(const TriMesh& mesh) {
  if (mesh.n_vertices() == 0) return 0;
  const Eigen::RowVector3d d = mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff();
  const double s = d.cwiseAbs().maxCoeff();  // scaled: 1e+300 coordinates do not overflow the squares
  return s > 0 && std::isfinite(s) ? s * (d / s).norm() : d.norm();
}

double total_edge_length(const TriMesh& mesh, const Connectivity& conn) {
  double sum = 0;
  for (int e = 0; e < conn.n_edges(); ++e) {
    const int h = conn.edge_halfedge(e);
    sum += (mesh.V.row(conn.from(h)) - mesh.V.row(conn.to(h))).norm();
  }
  return sum;
}

}  // namespace uvbrush
