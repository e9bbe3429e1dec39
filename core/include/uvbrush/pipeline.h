#pragma once

#include "uvbrush/assist/regions.h"
#include "uvbrush/assist/reparam.h"
#include "uvbrush/cut/cut_to_disk.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/param/disk.h"
#include "uvbrush/param/pack.h"
#include "uvbrush/param/stretch.h"
#include "uvbrush/param/uv_map.h"

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace uvbrush {

/// Parameter domain.
enum class Domain { Square, Circle };
/// Interior method: Yoshizawa's stretch minimisation or a plain convex-combination map.
enum class Method { Yoshizawa, Floater, MeanValue, Tutte };
Domain parse_domain(const std::string& s);
Method parse_method(const std::string& s);
const char* to_string(Domain d);
const char* to_string(Method m);

/// Settings of parameterize(). CLI flags of `uvbrush param` fill these fields.
struct ParamOptions {
  Domain domain = Domain::Square;
  Method method = Method::Yoshizawa;
  StretchOptions stretch = {};   ///< Yoshizawa settings; a plain map (`method` Floater, MeanValue,
                                 ///< Tutte) is one solve with those weights, Yoshizawa starts from
                                 ///< stretch.start (mean value by default)
  int corner_candidates = 1;     ///< square corner phases to try, keeping the lowest L2; >= 1
  CutOptions cut = {};           ///< topological surgery for meshes that are not disks
  bool allow_insertion = true;   ///< split unavoidable chords (R4) instead of failing
  int grid = 257;                ///< geometry-image size n the square boundary is quantised for
                                 ///< (G = n - 1 intervals per side, ALGORITHMS.md 7.2); >= 2
  PackOptions pack = {};         ///< atlas of a mesh with several parts (Project::map)
  /// Progress: (stage, fraction done in [0, 1]). Optional; called on the calling thread.
  std::function<void(const std::string&, double)> on_progress = {};
};

/// One part's chart in an atlas (ParamResult::charts).
struct ChartReport {
  int faces = 0, vertices = 0;     ///< of the part (faces of the repaired mesh, before insertion)
  int first_face = 0;              ///< its lowest face of the repaired mesh (names the part)
  std::optional<int> genus;
  int boundary_loops = 0;
  bool was_cut = false;
  Domain domain = Domain::Square;  ///< the circle when the square could not take the part
  double cut_percent = 0;
  int inserted_vertices = 0;
  UvMetrics metrics;               ///< of the part's own chart (scale-free)
  Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();  ///< placed UV box
  double scale = 1;                ///< chart UV -> atlas UV
  double area_share = 0;           ///< the part's 3D area / the mesh's
  double uv_share = 0;             ///< its UV area / the charts' UV area
};

/// A parameterization expressed on the input mesh plus diagnostics.
struct ParamResult {
  UvMap uv;                        ///< per-corner UVs, F_uv parallel to the input F
  UvMetrics metrics;               ///< uv_metrics() of the result on the input mesh
  Disk disk;                       ///< the chart that was mapped (wedges, loop)
  Eigen::MatrixX2d disk_uv;        ///< UV per wedge (= uv.uv)
  Eigen::VectorXd weights;         ///< final spring constants per disk half-edge
  std::vector<double> l2_history;  ///< Yoshizawa's accepted L2 sequence (the polish's result last)
  int iterations = 0;              ///< Yoshizawa solves after the first
  int polish_steps = 0;            ///< Newton steps of the polish taken (StretchOptions::polish_steps)
  double l2_before_polish = 0;     ///< L2 stretch of the last reweighting round
  int chords_on_a_side = 0;
  bool was_cut = false;            ///< false when the input already was a disk
  CutResult cut;                   ///< cut figures when was_cut
  int grid_intervals = 0;          ///< G of the constrained square boundary (0 when not cut)
  /// The mesh the map is expressed on: the input, plus `inserted_vertices` appended vertices
  /// (midpoints of split chords, R4) and the faces they create appended after the input's.
  TriMesh mesh;
  int inserted_vertices = 0;
  std::vector<int> face_parent;    ///< input face of every face of `mesh`
  std::map<std::string, double> time_ms;  ///< stage timings
  ParamOptions options;            ///< what it ran with (callbacks dropped)
  /// A mesh with several parts (Project::map): one chart per part, packed into the unit square;
  /// `disk`, `disk_uv`, `weights` and `cut` are then empty and `uv` is the atlas. Empty for one part.
  std::vector<ChartReport> charts;
  double packing_efficiency = 0;   ///< UV area of the charts / 1 (several parts)
};


/// `o` without its callbacks (what results keep of their options).
ParamOptions without_callbacks(ParamOptions o);

/// Maps a disk-topology mesh (one boundary loop, chi = 1) onto the unit square or circle.
/// Throws InvalidInput for other topologies, naming genus and loop count.
ParamResult parameterize_disk(const TriMesh& mesh, const ParamOptions& options = {});

/// Maps any connected manifold mesh: a disk directly (unless options.cut.augment = 1), any other
/// mesh (closed, any genus, several boundary loops) after cut_to_disk().
/// `cut`, when given, is a cut_to_disk() result of this mesh to reuse (the surgery does not depend
/// on the grid size, so maps for several geometry-image sizes share it).
ParamResult parameterize(const TriMesh& mesh, const ParamOptions& options = {}, const CutResult* cut = nullptr);

/// Rebuilds a ParamResult from a UV map on `mesh` (e.g. an OBJ written by `uvbrush param`): its
/// chart must be one disk with every boundary UV on the unit square's perimeter. The spring
/// constants are the map's reproducing_weights() (mean value coordinates in its UV rings; no
/// solve), the ones parameterize() hands over; `*warning` says when the map cannot have them.
/// Throws InvalidInput when the chart is not one square disk or has flipped triangles.
ParamResult chart_from_uv(const TriMesh& mesh, const UvMap& uv, std::string* warning = nullptr);

/// The wedges of a disk's R_f faces (`labels` per face): what both solvers keep fixed.
std::vector<int> fixed_wedges(const TriMesh& disk, const std::vector<Region>& labels);

/// Which re-parameterization of the seed thesis to run.
enum class AssistSolver { Descent, Spring };
AssistSolver parse_assist_solver(const std::string& s);

/// Settings of assist().
struct AssistOptions {
  AssistSolver solver = AssistSolver::Descent;
  double strength = 1.0;         ///< multiplies the eq. 3.4 weight of R_a faces; > 0
  DescentOptions descent = {};
  SpringOptions spring = {};
  /// Target density ratio R (0 = off): R_a's texel density (UV-area share / 3D-area share) R times
  /// the rest's. The strength is searched (secant / regula falsi steps on log strength, every
  /// solve from the initial map) until the ratio is within ratio_tolerance of R, or the closest
  /// reached is reported.
  double adjust_ratio = 0;
  double ratio_tolerance = 0.05;  ///< relative
  int ratio_solves = 10;          ///< solves of the search at most
};

/// A named part of R_a for assist(): faces of initial.mesh and its target ratio (0: none, the
/// group runs at AssistOptions::strength).
struct RatioGroup {
  std::string name;
  std::vector<int> faces;
  double ratio = 0;
};

/// One group's density ratio (its density over the non-R_a faces').
struct GroupRatioReport {
  std::string name;
  int faces = 0;         ///< its R_a faces (fixed ones do not count)
  double requested = 0;  ///< 0: no target
  double achieved = 0;
  double strength = 0;   ///< its weight's strength in the returned map
  bool met = false;      ///< within the tolerance (true without a target: nothing was missed)
};

/// How the target density ratio was met (AssistOptions::adjust_ratio).
struct RatioReport {
  double requested = 0;  ///< 0 when no ratio was asked
  double achieved = 0;   ///< R_a density / the rest's density, of the returned map (with groups: of the R_a faces in no group)
  double whole = 0;      ///< R_a (all of it) density / the rest's density
  double strength = 0;   ///< the strength that gave it
  int solves = 0;
  bool met = false;      ///< within the tolerance (with groups: every target, the groups' too)
  /// Per named group (assist()'s `groups`), then "adjust" for the R_a faces in no group when
  /// groups were given.
  std::vector<GroupRatioReport> groups;
};

/// An assisted map and how it compares with the initial one.
struct AssistResult {
  UvMap uv;                       ///< per-corner UVs on initial.mesh (same F_uv as the initial map)
  UvMetrics metrics;              ///< of the assisted map
  RegionReport adjust, fixed;     ///< per region; fixed.max_uv_change is 0 for the descent
  double weighted_before = 0, weighted_after = 0;  ///< Lw(M)
  int iterations = 0;             ///< descent: Newton steps + vertex sweeps; spring: re-solves
  int global_steps = 0;           ///< the descent's Newton steps (before its sweeps)
  std::vector<std::string> warnings;
  double time_ms = 0;
  AssistOptions options;          ///< what it ran with (callbacks dropped; a preview: spring, one iteration)
  RatioReport ratio;              ///< the density ratio R_a / rest (requested when adjust_ratio > 0)
  RegionSets regions;             ///< the regions as given (input face ids), when run through a Project
  /// Face weights of the spring solve that gave `uv` (its rounds: `iterations`); empty when `uv`
  /// is no spring solution (the descent, or the descent after a spring that folded). A remesh at a
  /// size the map does not fit re-solves the spring from these on the re-quantised initial map.
  Eigen::VectorXd spring_weights;
};

AssistOptions without_callbacks(AssistOptions o);

/// Re-parameterizes `initial` so that R_a gets more samples (seed thesis 3.4-3.6). `labels` has
/// one entry per face of initial.mesh; `n_input_vertices` is |V| of the input mesh for eq. 3.4.
/// Both solvers keep every R_f wedge bit-identical (the spring constrains them; if that folds a
/// triangle the descent is used, with a warning); an empty R_a returns the initial map.
/// `groups` (named parts of R_a, faces of initial.mesh, one group per face at most) get a strength
/// each, searched jointly until every group's density ratio is within the tolerance of its target;
/// the R_a faces in no group follow AssistOptions::adjust_ratio (or strength).
AssistResult assist(const ParamResult& initial, const std::vector<Region>& labels, int n_input_vertices,
                    const AssistOptions& options = {}, const std::vector<RatioGroup>& groups = {});

}  // namespace uvbrush
