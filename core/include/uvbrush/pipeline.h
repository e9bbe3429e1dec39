#pragma once

#include "uvbrush/cut/cut_to_disk.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/param/disk.h"
#include "uvbrush/param/stretch.h"
#include "uvbrush/param/uv_map.h"

#include <functional>
#include <map>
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
  StretchOptions stretch = {};   ///< Yoshizawa settings (start weights are taken from `method`
                                 ///< for plain maps and stay Floater's for Yoshizawa)
  int corner_candidates = 1;     ///< square corner phases to try, keeping the lowest L2; >= 1
  CutOptions cut = {};           ///< topological surgery for meshes that are not disks
  bool allow_insertion = true;   ///< split unavoidable chords (R4) instead of failing
  int grid = 257;                ///< geometry-image size n the square boundary is quantised for
                                 ///< (G = n - 1 intervals per side, ALGORITHMS.md 7.2); >= 2
  /// Progress: (stage, fraction done in [0, 1]). Optional; called on the calling thread.
  std::function<void(const std::string&, double)> on_progress = {};
};

/// A parameterization expressed on the input mesh plus diagnostics.
struct ParamResult {
  UvMap uv;                        ///< per-corner UVs, F_uv parallel to the input F
  UvMetrics metrics;               ///< uv_metrics() of the result on the input mesh
  Disk disk;                       ///< the chart that was mapped (wedges, loop)
  Eigen::MatrixX2d disk_uv;        ///< UV per wedge (= uv.uv)
  Eigen::VectorXd weights;         ///< final spring constants per disk half-edge
  std::vector<double> l2_history;  ///< Yoshizawa's accepted L2 sequence
  int iterations = 0;              ///< Yoshizawa solves after the first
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
};

/// Maps a disk-topology mesh (one boundary loop, chi = 1) onto the unit square or circle.
/// Throws InvalidInput for other topologies, naming genus and loop count.
ParamResult parameterize_disk(const TriMesh& mesh, const ParamOptions& options = {});

/// Maps any connected manifold mesh: a disk directly (unless options.cut.augment = 1), any other
/// mesh (closed, any genus, several boundary loops) after cut_to_disk().
ParamResult parameterize(const TriMesh& mesh, const ParamOptions& options = {});

}  // namespace uvbrush
