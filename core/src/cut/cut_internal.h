#pragma once

// Internal: the cut and the map hand an analysed system between them (the cut's mean-value
// factorisation of its disk serves the square map's first solve). The Project owns it; results
// never carry it (STYLE.md 4).

#include "uvbrush/cut/cut_to_disk.h"
#include "uvbrush/param/convex_map.h"
#include "uvbrush/pipeline.h"

#include <memory>

namespace uvbrush::detail {

/// cut_to_disk(); when augmentation keeps the first cut, *keep_solver receives its disk's analysed
/// system with the mean-value factorisation stashed (else it is reset).
CutResult cut_to_disk(const TriMesh& mesh, const Connectivity& conn, const CutOptions& options,
                      std::shared_ptr<PreparedConvexMap>* keep_solver);

/// A coarse copy of a mesh for CutOptions::coarse_above: rounds of independent shortest-edge
/// collapses (boundary vertices stay, topology and triangle orientations are kept) until at most
/// target_faces faces or a round removes < 1 %. fine_vertex[i] is the input vertex that coarse
/// vertex i is (at its own position).
struct CoarseCopy {
  TriMesh mesh;
  std::vector<int> fine_vertex;
};
CoarseCopy coarse_copy(const TriMesh& mesh, int target_faces);

/// parameterize() with a precomputed cut of `mesh` (may be null) and that cut's prepared system
/// (may be null; used only while its disk is the one mapped). `own_cut`: the precomputed cut is
/// cut_to_disk() of options.cut, so the untightened cut may be tried as well (a null cut may too).
ParamResult parameterize(const TriMesh& mesh, const ParamOptions& options, const CutResult* cut,
                         PreparedConvexMap* prepared, bool own_cut = false);

/// Per-edge flags of CutOptions::avoid_edges; throws InvalidInput on a pair that is not an edge.
std::vector<char> avoid_flags(const Connectivity& conn, const std::vector<std::array<int, 2>>& pairs);

/// The one disk decision: a mesh is cut unless it already is a disk and neither augmentation nor
/// user seams are asked for.
bool needs_cut(const Connectivity& conn, const ParamOptions& options);

/// The CutOptions parameterize() runs the cut with: options.cut plus the map's stretch settings.
CutOptions effective_cut_options(const ParamOptions& options);

/// Splits edge (a, b) of `m` at its midpoint (ALGORITHMS.md 3.3 rule R4): the new vertex is
/// appended; each face on the edge keeps its index for the half at its own first end of the edge
/// and appends the other half; `face_parent` grows with the appended faces' parents.
void split_edge(TriMesh& m, std::vector<int>& face_parent, int a, int b);

/// chart_from_uv() without recovering the spring constants (weights stay empty).
ParamResult chart_of_uv(const TriMesh& mesh, const UvMap& uv);
/// Sets ParamResult::weights of a chart read back to reproducing_weights() of its map (no solve);
/// returns a warning (empty when they reproduce it) and falls back to mean value weights when
/// the map has flipped or degenerate triangles.
std::string recover_spring_weights(ParamResult& chart);

}  // namespace uvbrush::detail
