#pragma once

#include <nlohmann/json.hpp>

#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/stretch_metrics.h"

namespace uvbrush::io {

/// JSON of the UV metrics, keys as in the CLI contract: faces, L2_stretch, Linf_stretch,
/// flipped, degenerate_uv, edge_distortion, angle_distortion, area_distortion, mips.
nlohmann::json to_json(const UvMetrics& m);

/// JSON of a mesh report: vertices, faces, components, boundary_loops, genus, manifold,
/// bbox_diagonal, problems (list of strings), plus euler_characteristic and repairs.
nlohmann::json to_json(const TriMesh& mesh, const MeshReport& r);

}  // namespace uvbrush::io
