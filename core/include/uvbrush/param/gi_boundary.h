#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"
#include "uvbrush/param/boundary.h"
#include "uvbrush/param/disk.h"

#include <vector>

namespace uvbrush {

/// The square boundary of a sliced mesh with the geometry-image constraints (Gu, Gortler, Hoppe
/// 2002; ALGORITHMS.md 7.2): cut-nodes on grid points of a G-interval grid, every cut-path and its
/// mate with the same integer length and mirrored placement (so seam edges have equal UV length
/// on both sides), the four corners at cut-nodes, no interior edge with both ends on one side.
struct GiBoundary {
  BoundaryUv boundary;             ///< UV per loop position, loop order; corners = loop positions
  int grid_intervals = 0;          ///< G: intervals per side
  int paths = 0;                   ///< cut-paths after corner promotion
  std::vector<int> node_positions; ///< loop positions that are nodes (corners included)
  std::vector<int> mate_of_position;  ///< loop edge i (w_i -> w_i+1) -> mate loop edge, -1 if unmated
  int rotation = 0;                ///< chosen phase r of the corner search
  double corner_cost = 0;
  /// False when every phase leaves a chord on a side; then `boundary` is unset and
  /// `bad_chords` lists, as input-vertex pairs, the chords of the phase with the fewest.
  bool feasible = true;
  std::vector<std::pair<int, int>> bad_chords;
};

/// Builds the constrained square boundary. `is_cut` marks the cut edges of `conn` (the uncut
/// mesh), input-boundary edges included. Throws InvalidInput when the grid is too coarse for the
/// cut. When every corner phase leaves a chord on a side, returns feasible = false with the chords
/// to split (ALGORITHMS.md 3.3 rule R4). `phase_rank` k > 0 takes the k-th cheapest chord-free
/// phase instead of the cheapest, among phases at least 4G / 16 apart (another placement of the
/// corners when the cheapest one's map folds); feasible = false with no chords when there is none.
GiBoundary geometry_image_boundary(const TriMesh& mesh, const Connectivity& conn, const std::vector<char>& is_cut,
                                   const Disk& disk, const Connectivity& disk_conn, int G = 256, int phase_rank = 0);

}  // namespace uvbrush
