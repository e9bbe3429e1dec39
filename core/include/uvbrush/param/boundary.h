#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"

#include <array>
#include <functional>
#include <utility>
#include <vector>

namespace uvbrush {

/// Boundary UVs of a disk, #loop by 2 in loop order, plus where the square's corners went.
struct BoundaryUv {
  Eigen::MatrixX2d uv;
  std::array<int, 4> corners{-1, -1, -1, -1};  ///< loop positions of the square corners; -1 on the circle
  int chords_on_a_side = 0;  ///< interior edges with both ends on one side (0 = bijective map)
  std::vector<std::pair<int, int>> bad_chords;  ///< those edges, as vertex pairs of the disk
};

/// Circle of centre (0.5, 0.5), radius 0.5, by 3D chord length along the loop.
BoundaryUv circle_boundary(const TriMesh& disk, const std::vector<int>& loop);

/// Unit square by chord length with the corners at the four loop vertices that split the loop
/// into the most nearly equal arcs, among the placements that leave no interior edge with both
/// ends on one side (Floater 2003's condition for a one-to-one map on a weakly convex polygon).
/// `candidate` = 0 takes the best placement; 1, 2, ... the next ones (for phase search).
/// When no equal-arc placement is chord-free, a local search (linear in the loop length) looks
/// near the best ones; failing that, the best placement is returned with its `bad_chords`.
/// `progress(fraction)` is called during that search (throw from it to cancel).
/// Throws InvalidInput when the loop has fewer than 4 vertices.
BoundaryUv square_boundary(const TriMesh& disk, const Connectivity& conn, const std::vector<int>& loop,
                           int candidate = 0, const std::function<void(double)>& progress = {});

/// Unit square with corners at the given loop positions (increasing), chord length in between.
BoundaryUv square_boundary_with_corners(const TriMesh& disk, const Connectivity& conn,
                                        const std::vector<int>& loop, const std::array<int, 4>& corners);

}  // namespace uvbrush
