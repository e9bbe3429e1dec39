#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/param/disk.h"
#include "uvbrush/param/stretch.h"

#include <functional>
#include <memory>
#include <array>
#include <string>
#include <vector>

namespace uvbrush {

/// Where the initial cut graph of a closed mesh with handles comes from.
enum class InitialCut {
  Auto,   ///< of Peel and Loops, the one whose circle map stretches less after its augmentation
  Peel,   ///< face peeling + pruning (Gu, Gortler, Hoppe 2002)
  Loops,  ///< a greedy shortest system of 2g loops through a base point (Erickson, Whittlesey 2005)
};
InitialCut parse_initial_cut(const std::string& name);  ///< "auto", "peel", "loops"; throws InvalidInput
const char* to_string(InitialCut c);

/// Settings of cut_to_disk().
struct CutOptions {
  /// The initial cut of a closed mesh of genus >= 1 (meshes with boundaries and genus 0 peel).
  InitialCut initial = InitialCut::Auto;
  int loop_bases = 4;          ///< base points tried for InitialCut::Loops / Auto (farthest-point order)
  /// Base points whose loops are candidates for the shortest homology basis (Erickson & Whittlesey
  /// 2005, section 5: the 2g shortest independent cycles wherever based; farthest-point order, the
  /// loop_bases first). 0 = off.
  int homology_bases = 16;
  /// Cut-paths replaced at most by tightening (each taken off, the annulus it leaves crossed by its
  /// shortest path; closed meshes with handles and meshes with several boundary loops). 0 = off.
  int tighten_steps = 64;
  /// How the shortest loops (genus >= 1) treat avoid_edges: 0 = as few as the topology allows (each
  /// costs a whole mesh's edge length more); > 0 = each costs this many times its length.
  double avoid_soft = 0;
  int seed_face = 0;           ///< face the peeling starts from
  /// Cut augmentation (Gu, Gortler, Hoppe 2002 with Yoshizawa on the circle, seed thesis 3.2):
  /// -1 = automatic (on for closed meshes and for g > 0 or several loops), 0 = off, 1 = on.
  int augment = -1;
  int max_augment = 50;        ///< augmentation steps at most
  /// Yoshizawa rounds of each circle map inside the augmentation loop. 1 by measurement (README
  /// "Performance", 11 closed shared meshes): the final L2 is lower or equal on 10 (armadillo
  /// 2.437 -> 1.587, cow 1.943 -> 1.568) and 2% higher on fandisk, with 2 solves per trial, not 6.
  int circle_rounds = 1;
  /// Settings of those circle maps (weights, eta, damping, LU backend); `max_iterations` is
  /// replaced by circle_rounds and the callback is not used. parameterize() passes its own
  /// ParamOptions::stretch here, so the cut and the final map solve alike.
  StretchOptions stretch = {};
  /// A trial whose first (mean-value) circle map is more than this fraction worse than the
  /// current cut's is rejected before its Yoshizawa rounds. 0.01 by measurement (README
  /// "Performance"): on the shared meshes every rejected trial was >= 3.3% worse there and every
  /// accepted one at most 0.02% worse, so no decision changes and half the trials' solves go.
  /// Infinity turns the screen off.
  double screen_margin = 0.01;
  int candidates = 16;         ///< worst-stretch vertices tried per step
  /// Hierarchical augmentation, opt-in: a mesh with more faces than coarse_above (-1 = off, the
  /// default) plans its augmentation on a coarse copy of about coarse_faces
  /// faces (shortest-edge collapses keeping the topology; each copy vertex is an input vertex):
  /// the copy's cut runs the trials, and its accepted paths' start vertices are joined in the
  /// same order to the full mesh's cut by the same shortest paths, with no circle map at full
  /// size. Off with seams or avoided edges (they name input edges). Not the default: on six
  /// meshes of 0.32-1.38M faces its square L2 ranged from 2.3 % lower to 9.6 % higher than the
  /// full-size trials' (README "Performance at scale"), at half the map time on 1.38M faces.
  /// On a closed mesh with handles the plan is the copy's own (Auto) cut's, applied to both full
  /// candidates, and each candidate is still compared by one full-size circle map.
  int coarse_above = -1;
  int coarse_faces = 100000;
  /// Edges (vertex pairs) the cut keeps off where the topology allows: the peeling crosses them
  /// first, and the genus-0 seed cut, shortcuts, straightening and augmentation paths never take
  /// them. For polygons fan-triangulated by a front end (their diagonals) and painted regions.
  /// Throws InvalidInput on a pair that is not an edge.
  std::vector<std::array<int, 2>> avoid_edges = {};
  /// Seams the user drew: vertex pairs, each the edge between them or else the shortest edge path
  /// from one to the other. Each is put on the cut (joined to it by a shortest path when apart)
  /// unless that would cut a piece off the disk; CutResult says which were refused. A mesh that
  /// already is a disk is cut when seams are given.
  std::vector<std::array<int, 2>> seams = {};
  /// Called after each accepted augmentation step (step, circle L2). Optional.
  std::function<void(int, double)> on_augment = {};
  /// Progress ("cut", fraction): before each shortest-loops base point, each candidate's
  /// augmentation and each augmentation trial. Optional; may throw to cancel.
  std::function<void(const std::string&, double)> on_progress = {};
};

/// A cut of a mesh into one disk and the sliced disk itself.
struct CutResult {
  std::vector<char> is_cut;        ///< per edge of the input connectivity (input boundary edges included)
  Disk disk;                       ///< the opened mesh: wedges, faces over wedges, boundary loop
  int cut_edges = 0;               ///< non-boundary cut edges
  double cut_percent = 0;          ///< cut length / total edge length x 100 (seed thesis Table 4.1)
  int cut_nodes = 0;               ///< cut vertices of cut-degree != 2 (input boundary edges count)
  int cut_paths = 0;               ///< boundary paths of the disk between node wedges
  InitialCut initial = InitialCut::Peel;  ///< which initial cut was kept (Peel or Loops)
  int augment_iterations = 0;      ///< accepted augmentation steps (paths added; with a coarse plan, its starts not already on the cut)
  std::vector<int> augment_starts; ///< the input vertex each of those paths starts from, in order
  int augment_coarse_faces = 0;    ///< faces of the coarse copy the augmentation was decided on (0 = none)
  int straightened_paths = 0;      ///< cut-paths replaced by shorter ones (Gu et al. 2002)
  int tightened_paths = 0;         ///< cut-paths replaced by the shortest path across their annulus
  /// Circle L2 stretch before and after each accepted step (with a coarse plan: the copy's).
  std::vector<double> augment_l2;
  int screened_trials = 0;         ///< trials rejected by CutOptions::screen_margin
  int avoided_cut = 0;             ///< CutOptions::avoid_edges edges the topology still needed on the cut
  int seams_honoured = 0;          ///< CutOptions::seams on the cut
  std::vector<int> seams_refused;  ///< indices into CutOptions::seams that would have cut a piece off
  /// The fill-reducing elimination order of the disk's convex-map system as input vertex ids
  /// (empty when the cut solved no circle map at full size or its solver kept none). Every map
  /// of this disk analyses with it, so that a map's last bits do not depend on whether the cut's
  /// own analysed system served it (the last accepted trial's order is a restriction of earlier ones).
  std::vector<int> disk_order;
  /// InitialCut::Auto on a closed mesh with handles: the candidate whose circle map stretched
  /// more (at most one). The circle map does not predict the square map's stretch (fertility:
  /// circle 3.77 vs 4.03, square 1.94 vs 1.60), so parameterize() maps it too on the square and
  /// keeps the lower L2; the result it returns carries none.
  std::vector<CutResult> alternatives;
};

/// Cuts a connected, manifold, oriented mesh of any genus with any number of boundary loops
/// into one topological disk (Gu et al. 2002: face peeling + pruning, two edges at the most
/// curved vertex for a closed genus-0 mesh, then augmentation toward the worst stretch) and
/// slices it open. Throws InvalidInput for several components.
CutResult cut_to_disk(const TriMesh& mesh, const Connectivity& conn, const CutOptions& options = {});

/// Slices `mesh` along the edges marked in `is_cut` (one wedge per fan sector) and returns the
/// opened mesh. Throws InvalidInput when the result is not one disk. With `disk_conn`, the
/// opened mesh's connectivity (built for that check) is handed out rather than dropped.
Disk slice_along(const TriMesh& mesh, const Connectivity& conn, const std::vector<char>& is_cut,
                 std::unique_ptr<Connectivity>* disk_conn = nullptr);

}  // namespace uvbrush
