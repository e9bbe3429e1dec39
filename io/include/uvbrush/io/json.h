#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

#include "uvbrush/assist/reparam.h"
#include "uvbrush/errors.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::io {

/// JSON of the UV metrics, keys as in the CLI contract: faces, L2_stretch, Linf_stretch,
/// flipped, degenerate_uv, edge_distortion, angle_distortion, area_distortion, mips.
nlohmann::json to_json(const UvMetrics& m);
/// The repairs as a list of {kind, count, where, vertices_added, message}.
nlohmann::json repairs_json(const RepairResult& r);
/// Where the vertices of a map's mesh come from: {"input": the input's #V (first, in order),
/// "repair_copies": copies the splits appended next, "inserted": chord midpoints after those,
/// "first_appended": the index of the first appended vertex}.
nlohmann::json vertex_list_json(int input_vertices, const RepairResult& r, const ParamResult& map);

/// JSON of a mesh report: vertices, faces, components, boundary_loops, genus, manifold,
/// bbox_diagonal, problems (list of strings), plus euler_characteristic and repairs.
nlohmann::json to_json(const TriMesh& mesh, const MeshReport& r);

/// JSON of a region report: faces, L2_stretch, density_before, density_after, max_uv_change.
nlohmann::json to_json(const RegionReport& r);

/// JSON of an assisted map (the `uvbrush assist --json` and API contract): the metrics keys plus
/// iterations, initial, weighted_L2_before/after, adjust, fixed, max_fixed_uv_change, assist_ms.
nlohmann::json to_json(const AssistResult& r, const ParamResult& initial);
/// The same plus the solver, strength, options and warnings: the report of `uvbrush assist --json`.
nlohmann::json to_json(const AssistResult& r, const ParamResult& initial, const AssistOptions& options);

/// JSON of Metro distances: max, mean, rms, a_to_b_*, b_to_a_*, diag, *_pct_diag, samples_*.
nlohmann::json to_json(const HausdorffResult& r);

/// JSON of the initial map (the `uvbrush param --json` contract): the metrics keys plus method,
/// domain, iterations, l2_history, polish_steps, l2_before_polish, chords_on_a_side, stage_ms,
/// uv_count, was_cut and, when cut,
/// cut_edges, cut_percent, cut_nodes, cut_paths, augment_iterations, augment_l2, grid_intervals,
/// inserted_vertices; `options` echoes the settings.
nlohmann::json to_json(const ParamResult& r, const ParamOptions& options);

/// JSON of a remesh report (the one every front end sends): map, n, grid, fit, requantized,
/// requantized_by, max_uv_displacement, moved_nodes, raw_vertices, raw_faces, vertices, faces, dropped_faces,
/// tips, fallback_samples, manifold, components, boundary_loops, genus, input_genus, problems,
/// hausdorff and hausdorff_adjust (when measured), adjust_faces, time_ms, stage_ms.
nlohmann::json to_json(const RemeshReport& r);

/// JSON of what a map supports: quantum, min_grid, max_grid, suggested.
nlohmann::json to_json(const GridSupport& g);

/// The options of each stage as flat JSON objects whose keys are the CLI's flag names with '_'
/// for '-': from_json starts from the defaults, takes only known keys (InvalidOption otherwise,
/// naming the key), and checks the ranges (check_options); to_json writes every field.
nlohmann::json to_json(const ParamOptions& o);
nlohmann::json to_json(const AssistOptions& o);
nlohmann::json to_json(const RemeshOptions& o);
nlohmann::json to_json(const PipelineOptions& o);
/// [[a, b], ...] as vertex pairs (avoid_edges, seams); throws InvalidOption naming `key`.
std::vector<std::array<int, 2>> vertex_pairs(const nlohmann::json& list, const std::string& key);
ParamOptions param_options_from_json(const nlohmann::json& j, ParamOptions defaults = {});
AssistOptions assist_options_from_json(const nlohmann::json& j, AssistOptions defaults = {});
RemeshOptions remesh_options_from_json(const nlohmann::json& j, RemeshOptions defaults = {});
PipelineOptions pipeline_options_from_json(const nlohmann::json& j, PipelineOptions defaults = {});

/// JSON nesting accepted from users (request bodies, selection files, configs).
inline constexpr int kMaxJsonDepth = 64;
/// Parses `text`, refusing nesting deeper than kMaxJsonDepth before it is built (IoError naming
/// `name`); malformed text is an IoError too.
nlohmann::json parse_json_limited(const std::string& text, const std::string& name);

/// Throws IoError when `text` nests arrays and objects deeper than kMaxJsonDepth, without parsing
/// it (strings skipped, any encoding): for JSON another reader takes next (glTF for Assimp).
void check_json_depth(std::string_view text, const std::string& name);

/// The error type of an exception as the front ends report it: "usage" (InvalidOption),
/// "invalid_input", "io_error", "solver_failure", "out_of_memory" or "internal".
const char* error_type(const std::exception& e);
/// The hint of an InvalidInput / SolverFailure (Hint::None for others).
Hint error_hint(const std::exception& e);

}  // namespace uvbrush::io
