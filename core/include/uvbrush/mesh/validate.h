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
  ZeroArea,             ///< A3 <= 1e-14 * mean A3 (repaired: face dropped)
  NonManifoldEdge,      ///< an edge with more than two faces (repaired: split into manifold fans)
  NonManifoldVertex,    ///< a vertex whose faces form several fans (repaired: one vertex per fan)
  InconsistentOrientation,  ///< neighbours disagree on orientation (repaired when orientable)
  NonOrientable,        ///< no consistent orientation exists (refused)
  SeveralComponents,    ///< more than one connected component (mapped as one chart each)
  UnreferencedVertices, ///< vertices without faces (kept, ignored)
  DuplicateFace         ///< a face with the vertex set of an earlier one (repaired: dropped)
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

/// The component of every vertex through shared faces: its smallest vertex index (unreferenced
/// vertices are their own). One union-find pass over F.
std::vector<int> vertex_components(const Eigen::MatrixX3i& F, int n_vertices);

/// Which repairs prepare_mesh() may make; a repair switched off makes its problem fatal.
struct RepairOptions {
  /// Zero-area faces (A3 <= 1e-14 * mean A3: slivers whose corners are collinear or coincide) and
  /// faces repeating an earlier face's vertices are dropped (their ids vanish from kept_faces).
  bool drop_degenerate = true;
  /// Non-manifold edges (3+ faces) and bow-tie vertices are split into manifold fans: faces are
  /// linked only across edges with exactly two faces, and every fan of a vertex after its first
  /// gets a copy of it, appended after the input's vertices (RepairResult::vertex_source).
  bool split_nonmanifold = true;
  /// Faces whose orientation disagrees with their part's majority are reversed.
  bool reorient = true;
};

/// One repair prepare_mesh() made: what, how many, where.
struct RepairRecord {
  std::string kind;        ///< "repeated_vertex", "zero_area", "duplicate_face", "non_manifold_edge",
                           ///< "non_manifold_vertex", "orientation"
  int count = 0;           ///< faces dropped / edges or vertices split / faces reversed
  std::vector<int> where;  ///< the first (at most 16) input face ids, or input vertex ids for the splits
  int vertices_added = 0;  ///< copies appended by a split
  std::string message;     ///< the same in one line (also in RepairResult::repairs)
};

/// A mesh ready for the pipeline plus the repairs made.
struct RepairResult {
  TriMesh mesh;                       ///< input vertices in input order, then the copies splits made
  std::vector<std::string> repairs;   ///< one line per repair (e.g. "reoriented 12 faces")
  std::vector<RepairRecord> records;  ///< the same, structured
  std::vector<int> kept_faces;        ///< input face index of each output face
  std::vector<int> vertex_source;     ///< input vertex of each output vertex (identity for the first #V)
  MeshReport report;                  ///< validate() of `mesh` (reused from the input's when nothing was repaired)
};

/// Applies the repairs (drop faces with a repeated vertex; per `options`, drop zero-area and
/// duplicate faces and split non-manifold edges and bow-tie vertices; make the orientation
/// consistent, choosing the one most faces of each component have) and throws
/// InvalidInput naming the first problem it cannot repair (empty, NaN, index, scale, a part that
/// is not orientable, or one whose repair is switched off). Several components are kept (the
/// report counts them); unreferenced vertices are kept.
RepairResult prepare_mesh(const TriMesh& mesh, const RepairOptions& options = {});

}  // namespace uvbrush
