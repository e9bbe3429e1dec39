#pragma once

#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/tri_mesh.h"

#include <vector>

namespace uvbrush {

/// A topological disk to parameterize: wedge positions and faces over wedges (face order is the
/// input's), the input vertex of each wedge, and the boundary loop with the interior on its left.
/// For a mesh that is already a disk, wedges are its referenced vertices.
struct Disk {
  TriMesh mesh;                   ///< #W wedge positions, #F faces over wedges
  std::vector<int> wedge_vertex;  ///< #W: input vertex index of each wedge
  std::vector<int> loop;          ///< boundary wedges in order, interior on the left
};

/// Wraps a mesh that is one disk (one component, one boundary loop, Euler characteristic 1).
/// Throws InvalidInput naming genus and loop count otherwise ("run cut_to_disk first").
Disk disk_from_mesh(const TriMesh& mesh, const Connectivity& conn);

/// An order of input vertices (e.g. CutResult::disk_order) as `disk`'s interior wedges: each
/// interior wedge is the one copy of its input vertex; boundary vertices and ids the disk does
/// not have are skipped.
std::vector<int> interior_wedge_order(const Disk& disk, const std::vector<int>& input_order);

}  // namespace uvbrush
