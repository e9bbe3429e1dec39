#pragma once

#include <nlohmann/json.hpp>

#include "uvbrush/assist/reparam.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/pipeline.h"

namespace uvbrush::io {

/// JSON of the UV metrics, keys as in the CLI contract: faces, L2_stretch, Linf_stretch,
/// flipped, degenerate_uv, edge_distortion, angle_distortion, area_distortion, mips.
nlohmann::json to_json(const UvMetrics& m);

/// JSON of a mesh report: vertices, faces, components, boundary_loops, genus, manifold,
/// bbox_diagonal, problems (list of strings), plus euler_characteristic and repairs.
nlohmann::json to_json(const TriMesh& mesh, const MeshReport& r);

/// JSON of a region report: faces, L2_stretch, density_before, density_after, max_uv_change.
nlohmann::json to_json(const RegionReport& r);

/// JSON of an assisted map (the `uvbrush assist --json` and API contract): the metrics keys plus
/// iterations, initial, weighted_L2_before/after, adjust, fixed, max_fixed_uv_change, assist_ms.
nlohmann::json to_json(const AssistResult& r, const ParamResult& initial);

/// JSON of Metro distances: max, mean, rms, a_to_b_*, b_to_a_*, diag, *_pct_diag, samples_*.
nlohmann::json to_json(const HausdorffResult& r);

}  // namespace uvbrush::io
