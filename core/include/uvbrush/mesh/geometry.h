#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"

#include <vector>

namespace uvbrush {

/// 3D face areas, #F.
Eigen::VectorXd face_areas(const TriMesh& mesh);
/// Unit face normals, #F by 3 (zero rows for zero-area faces).
Eigen::MatrixX3d face_normals(const TriMesh& mesh);
/// Corner angles in radians, #F by 3; entry (f, k) is the angle at F(f, k).
Eigen::MatrixX3d corner_angles(const TriMesh& mesh);
/// Discrete Gaussian curvature as angle defect, #V: 2pi - sum of angles at an interior vertex,
/// pi - sum at a boundary vertex, 0 at unreferenced vertices. Sums to 2 pi chi (Gauss-Bonnet).
Eigen::VectorXd angle_defect(const TriMesh& mesh, const Connectivity& conn);
/// Angle in radians between the normals of the two faces of each edge, #E (0 on the boundary).
Eigen::VectorXd dihedral_angles(const TriMesh& mesh, const Connectivity& conn);
/// Edges whose normal angle exceeds `threshold_rad`, as edge ids.
std::vector<int> sharp_edges(const TriMesh& mesh, const Connectivity& conn, double threshold_rad);
/// Length of the bounding-box diagonal.
double bbox_diagonal(const TriMesh& mesh);
/// Sum of all edge lengths (each undirected edge once).
double total_edge_length(const TriMesh& mesh, const Connectivity& conn);

}  // namespace uvbrush
