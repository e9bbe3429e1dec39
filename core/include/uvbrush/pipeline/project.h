#pragma once

#include "uvbrush/assist/regions.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/remesh/geometry_image.h"
#include "uvbrush/remesh/requantize.h"

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace uvbrush {

/// The maps a Project holds: the initial map and one assisted map per solver, plus the live
/// spring preview.
enum class MapSlot { Initial, Descent, Spring, Preview };
/// Parses "initial" / "descent" / "spring" / "preview"; throws InvalidInput otherwise.
MapSlot parse_map_slot(const std::string& s);
const char* to_string(MapSlot s);
MapSlot slot_of(AssistSolver s);

/// Settings of Project::remesh(). The defaults are the ones every front end uses.
struct RemeshOptions {
  int grid = 64;          ///< n: an n x n geometry image; [kMinGrid, kMaxGrid]
  bool evaluate = true;   ///< Metro distances to the input, global and (when painted) on R_a
  HausdorffOptions hausdorff = {};  ///< sampling of the distances (faces_a is set for R_a)
  LuBackend backend = LuBackend::Auto;  ///< the re-quantization's re-embedding solve
  /// Progress: (stage, fraction in [0, 1]). Optional; may throw to cancel.
  std::function<void(const std::string&, double)> on_progress = {};
};

/// A remesh of one map and its evaluation: the one report every front end formats.
struct RemeshReport {
  MapSlot slot = MapSlot::Initial;
  int n = 0;                         ///< grid size n (n x n samples)
  RemeshOptions options;             ///< what it ran with (without the callback)
  RemeshResult remesh;
  GridFit fit = GridFit::Exact;      ///< how the map served n
  double max_uv_displacement = 0;    ///< of the re-quantization (0 when exact)
  int moved_nodes = 0;               ///< cut-nodes the re-quantization moved onto the n-grid
  /// How a map that does not fit n was re-quantised: "re-embedding" (mean value weights of its UV
  /// triangulation, ALGORITHMS.md 7.3) or "spring re-solve" (a spring map: its solve repeated, same
  /// weights and rounds, on the re-quantised initial map); empty when the map fits.
  std::string requantized_by;
  MeshReport check;                  ///< validate() of the stitched remesh
  std::optional<int> input_genus;    ///< of the project's mesh
  std::optional<HausdorffResult> hausdorff;         ///< input vs remesh (when evaluated)
  std::optional<HausdorffResult> hausdorff_adjust;  ///< input's R_a faces -> remesh (when painted)
  int adjust_faces = 0;              ///< R_a faces of the input the restricted distance sampled
  /// True when the stitched remesh is manifold with the input's genus and boundary loop count;
  /// false at sizes too coarse for the cut's short paths (then `warnings` says what changed).
  bool topology_kept = true;
  std::vector<std::string> warnings;
  std::map<std::string, double> time_ms;
  /// A mesh with several parts: one n x n geometry image per part (this report's meshes are
  /// theirs, side by side; `remesh.image` is the first part's, each part's is in its report).
  std::vector<std::shared_ptr<const RemeshReport>> parts;
};

/// Valid ranges of the options: the one place they are written. Each throws InvalidOption naming
/// the field, its value and its range. CLI flags, JSON keys and bindings check through these.
void check_options(const ParamOptions& o);
void check_options(const AssistOptions& o);
void check_options(const RemeshOptions& o);

/// One mesh through the whole pipeline, with the state that lives between calls (the cut and its
/// analysed system, the spring solver of the preview, the maps, the input <-> map index maps).
/// Every front end (CLI, HTTP server, bindings) is a translation to these methods; caches are
/// private state here, never fields of results.
///
/// Regions are always given as face ids of the mesh *as given to the constructor* (after polygon
/// fan triangulation, in file order); the project maps them to its repaired mesh and to faces that
/// vertex insertion split.
///
/// Thread-safety: the const accessors may run on any thread while one mutating call (map, assist,
/// preview, remesh, adopt_map) runs on another; mutating calls must not overlap each other.
class Project {
 public:
  /// Validates and repairs `input` (prepare_mesh() with `repairs`); throws InvalidInput naming
  /// the first problem it cannot repair (a part that is not orientable, NaN, a repair switched off).
  explicit Project(TriMesh input, const RepairOptions& repairs = {});
  ~Project();
  Project(Project&&) noexcept;
  Project& operator=(Project&&) noexcept;

  /// A project of the same mesh with none of this one's maps or caches (skips the validation:
  /// a server's tabs that start from one mesh).
  Project unmapped_copy() const;

  const TriMesh& input() const;          ///< as given
  const RepairResult& prepared() const;  ///< the repaired mesh, its repairs, kept_faces, report
  const TriMesh& mesh() const { return prepared().mesh; }
  /// Connected parts of the repaired mesh. map() gives each its own chart, packed into the unit
  /// square (ParamResult::charts); remesh() gives each its own n x n geometry image (every chart
  /// on the square), adopt_map() takes such an atlas back; assist and the preview need one part.
  int parts() const;

  // ---- regions ----
  /// Throws InvalidInput naming the first id outside [0, #input faces).
  void check_regions(const RegionSets& input_faces) const;
  /// Input face ids of faces of the repaired mesh, and back (faces dropped by repairs vanish).
  std::vector<int> input_faces_of(const std::vector<int>& prepared_faces) const;
  std::vector<int> prepared_faces_of(const std::vector<int>& input_faces) const;
  /// Selectors, as input face ids: faces at edges whose normals turn by more than angle_deg;
  /// faces whose centroid lies in a ball; `input_faces` grown by `rings` rings of neighbours.
  std::vector<int> sharp_faces(double angle_deg) const;
  std::vector<int> sphere_faces(const Eigen::Vector3d& center, double radius) const;
  std::vector<int> grown_faces(const std::vector<int>& input_faces, int rings) const;
  /// Faces of the repaired mesh in each region (a face in both is fixed); *n_both counts those.
  RegionSets prepared_regions(const RegionSets& input_faces, int* n_both = nullptr) const;
  /// One label per face of the initial map's mesh (inserted faces inherit their parent's).
  /// Throws InvalidInput before map() or on a bad id.
  std::vector<Region> map_labels(const RegionSets& input_faces) const;
  /// The same on a given initial map (one the caller holds, should another map() publish a new one).
  std::vector<Region> map_labels(const RegionSets& input_faces, const ParamResult& initial) const;
  /// The input face of every face of `map`'s mesh, or of the repaired mesh when `map` is null
  /// (take `map` from initial() once, so that mesh and ids stay of one map).
  std::vector<int> input_faces_of_map(const ParamResult* map) const;

  /// `options` with the seam controls of `input_faces` (seams, no_seam, seams_avoid_adjust) as
  /// CutOptions::seams and avoid_edges (the edges of the no-seam and, when asked, the R_a faces).
  /// Throws InvalidInput naming a face or vertex id out of range.
  ParamOptions seam_options(ParamOptions options, const RegionSets& input_faces) const;

  // ---- maps ----
  /// Computes the initial map (cut when the mesh is not a disk, then parameterize()). The cut is
  /// kept and reused by the next map() with the same cut settings; every assisted map and remesh
  /// of the previous initial map is dropped.
  std::shared_ptr<const ParamResult> map(const ParamOptions& options = {});
  /// Takes a square map written by uvbrush (e.g. `param` output read back) as the initial map:
  /// `map_mesh` must be this project's mesh, optionally with appended vertices and faces (vertex
  /// insertion). `*warning` tells when the spring constants cannot be recovered.
  std::shared_ptr<const ParamResult> adopt_map(const TriMesh& map_mesh, const UvMap& uv);
  std::shared_ptr<const ParamResult> initial() const;  ///< null before map() / adopt_map()

  /// Re-parameterizes the initial map for these regions; the result goes to the solver's slot.
  std::shared_ptr<const AssistResult> assist(const RegionSets& input_faces, const AssistOptions& options = {});
  /// One spring re-solve (the live preview of a brush stroke); the analysed system is kept
  /// between calls. Goes to MapSlot::Preview.
  std::shared_ptr<const AssistResult> preview(const RegionSets& input_faces, double strength = 1.0);
  /// Builds the preview's spring solver now (so that the first stroke is fast).
  void prepare_preview();
  /// The assisted map in a slot (Descent, Spring, Preview); null when there is none.
  std::shared_ptr<const AssistResult> assisted(MapSlot slot) const;
  /// UVs of any slot; throws InvalidInput when the slot is empty.
  UvMap uv(MapSlot slot) const;

  // ---- geometry images ----
  /// Which sizes the initial map serves (throws InvalidInput when it is not a square map).
  GridSupport grid_support() const;
  /// Geometry-image remesh of a slot's map at options.grid, re-quantised when the map's boundary
  /// does not fit (ALGORITHMS.md 7.3), validated and (options.evaluate) measured against the
  /// mesh, also on the R_a faces of `input_faces`. Kept as the slot's last remesh.
  std::shared_ptr<const RemeshReport> remesh(MapSlot slot, const RemeshOptions& options = {},
                                             const RegionSets& input_faces = {});
  std::shared_ptr<const RemeshReport> last_remesh(MapSlot slot) const;  ///< null when none

  /// Warnings of the last map / adopt_map (e.g. spring constants not recovered).
  std::vector<std::string> warnings() const;

 private:
  Project();  // empty, for unmapped_copy()
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Settings of run_pipeline(): the seed thesis's chapter-4 experiment on one mesh.
struct PipelineOptions {
  ParamOptions map = {};      ///< the one initial map (every grid size is served from it)
  AssistOptions assist = {};  ///< shared by every solver run (`solver` is taken from `solvers`)
  std::vector<AssistSolver> solvers = {AssistSolver::Descent, AssistSolver::Spring};
  std::vector<int> grids = {kThesisGrids.begin(), kThesisGrids.end()};  ///< remesh sizes (M1..M4)
  RemeshOptions remesh = {};  ///< `grid` is taken from `grids`
  /// Progress: (stage, fraction in [0, 1]). Optional.
  std::function<void(const std::string&, double)> on_progress = {};
};

/// What run_pipeline() produced.
struct PipelineResult {
  std::shared_ptr<const ParamResult> initial;
  int initial_maps = 0;  ///< maps computed (1: every grid size re-quantises the same map)
  std::map<MapSlot, std::shared_ptr<const AssistResult>> assisted;  ///< per solver (when painted)
  std::vector<std::shared_ptr<const RemeshReport>> remeshes;       ///< per grid, then per map
  RegionSets regions;        ///< the repaired mesh's faces per region
  int n_both = 0;            ///< faces given in both regions (fixed)
  double time_ms = 0;
};

void check_options(const PipelineOptions& o);

/// The whole pipeline on a project: one initial map, one assisted map per solver (when
/// `input_faces` paints something), remeshes of every map at every size with their distances.
PipelineResult run_pipeline(Project& project, const RegionSets& input_faces, const PipelineOptions& options = {});

}  // namespace uvbrush
