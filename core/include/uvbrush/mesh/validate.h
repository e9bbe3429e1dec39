#pragma once

#include "uvbrush/mesh/tri_mesh.h"

#include <optional>
#include <string>
#include <vector>

namespace uvbrush {

/// The largest mesh (faces) the server and `uvbrush batch` take by default.
inline constexpr int kDefaultMaxFaces = 4'000'000;

/// The sizes (largest bounding-box side) the pipeline computes in double precision: squared
/// lengths of coordinates beyond them overflow or underflow. Measured: fandisk maps identically
/// scaled from 1e-60 to 1e+60 and fails at 1e+-100.
inline constexpr double kMinExtent = 1e-50, kMaxExtent = 1e50;

/// Classes of mesh problems that validate() recognises.
enum class ProblemKind {
  Empty,                ///< no faces
  NonFinite,            ///< NaN or Inf coordinate
  Scale,                ///< the bounding box is beyond [kMinExtent, kMaxExtent] (refused)
  IndexOutOfRange,      ///< face index outside [0, #V)
  RepeatedVertex,       ///< a face uses one vertex twice (repaired: face dropped)
  ZeroArea,             ///< A3 <= 1e-14 * mean A3 (refused)
  NonManifoldEdge,      ///< an edge with more than two faces (refused)
  NonManifoldVertex,    ///< a vertex whose faces form several fans (refused)
  InconsistentOrientation,  ///< neighbours disagree on orientation (repaired when orientable)
  NonOrientable,        ///< no consistent orientation exists (refused)
  SeveralComponents,    ///< more than one connected component (refused by param)
  UnreferencedVertices  ///< vertices without faces (kept, ignored)
};

/// One problem: its class, whether the parameterization pipeline refuses it, and a message that
/// names the first offending element.
struct MeshProblem {
  ProblemKind kind = ProblemKind::Empty;
  bool fatal = true;
  int count = 0;  ///< how many elements are affected
  std::string message;
};

/// What validate() found.
struct MeshReport {
  std::vector<MeshProblem> problems;
  bool manifold = false;      ///< edge- and vertex-manifold and orientable (after reorientation)
  int components = 0;         ///< connected components (via shared vertices)
  std::optional<int> boundary_loops;  ///< known when manifold
  std::optional<int> genus;           ///< total genus over components; known when manifold
  std::optional<int> euler_characteristic;
  int referenced_vertices = 0;
};

/// Checks a mesh for everything in ProblemKind, cheapest first. Never throws.
MeshReport validate(const TriMesh& mesh);

/// A mesh ready for the pipeline plus the repairs made.
struct RepairResult {
  TriMesh mesh;
  std::vector<std::string> repairs;  ///< one line per repair (e.g. "reoriented 12 faces")
  std::vector<int> kept_faces;       ///< input face index of each output face
  MeshReport report;                 ///< validate() of `mesh` (reused from the input's when nothing was repaired)
};

/// Applies the unambiguous repairs (drop faces with a repeated vertex, make the orientation
/// consistent, choosing the one that keeps face 0 of each component) and throws InvalidInput
/// naming the first fatal problem otherwise (empty, NaN, index, zero area, non-manifold,
/// non-orientable, several components). Unreferenced vertices are kept.
RepairResult prepare_mesh(const TriMesh& mesh);

}  // namespace uvbrush
