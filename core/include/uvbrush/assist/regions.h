#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"

#include <array>
#include <string>
#include <vector>

namespace uvbrush {

/// Per-face region labels of the seed thesis: R_a ("adjust", more resolution) and R_f ("fixed").
enum class Region : signed char { None = -1, Adjust = 0, Fixed = 1 };

/// A named part of R_a with its own target density ratio (AssistOptions::adjust_ratio per group).
struct AdjustGroup {
  std::string name;
  std::vector<int> faces;   ///< face ids; they are R_a faces whether or not `adjust` lists them
  double adjust_ratio = 0;  ///< this group's density over the rest's (the non-R_a faces); 0: no target
};

/// Face sets as 0-based face ids; a face in both is fixed. The seam controls drawn with them
/// shape the initial map's cut (Project::seam_options()), not the re-parameterization.
struct RegionSets {
  std::vector<int> adjust;
  std::vector<int> fixed;
  /// Named parts of R_a, each with its own target ratio (a face in one group at most). The global
  /// adjust_ratio then applies to the R_a faces in no group.
  std::vector<AdjustGroup> groups = {};
  std::vector<std::array<int, 2>> seams = {};  ///< vertex pairs the cut must contain (CutOptions::seams)
  std::vector<int> no_seam = {};               ///< faces no cut edge may touch where the topology allows
  bool seams_avoid_adjust = false;             ///< keep cut edges off the R_a faces too
  double adjust_ratio = 0;                     ///< target density ratio (AssistOptions::adjust_ratio) when > 0
};

/// Throws InvalidInput unless `name` can name a group: 1-200 printable characters, not "adjust"
/// (the name reports give the R_a faces in no group).
void check_group_name(const std::string& name);

/// Labels per face (#F) from the sets. Throws InvalidInput on an id outside [0, n_faces).
/// `*n_both`, when given, receives how many faces were in both sets (they become fixed).
std::vector<Region> region_labels(const RegionSets& sets, int n_faces, int* n_both = nullptr);

/// Faces touching an edge across which the face normals turn by more than `angle_deg`.
std::vector<int> faces_at_sharp_edges(const TriMesh& mesh, const Connectivity& conn, double angle_deg);
/// Faces whose centroid lies in the ball (center, radius).
std::vector<int> faces_in_sphere(const TriMesh& mesh, const Eigen::Vector3d& center, double radius);
/// `faces` grown by `rings` rings of faces sharing a vertex; sorted, unique.
std::vector<int> grow_faces(const TriMesh& mesh, const std::vector<int>& faces, int rings);

/// Face weight of the seed thesis's eq. 3.4 times `strength`: for an R_a face
/// strength * log|V| * max(1, K(v1) + K(v2) + K(v3)) with K the angle defect of the input mesh;
/// 1 for every other face. #F. `n_input_vertices` is the |V| of the log (the input mesh before any
/// vertex insertion); -1 takes the referenced vertices of `mesh`.
Eigen::VectorXd face_weights(const TriMesh& mesh, const Connectivity& conn, const std::vector<Region>& labels,
                             double strength = 1.0, int n_input_vertices = -1);

}  // namespace uvbrush
