#pragma once

#include "uvbrush/assist/regions.h"
#include "uvbrush/mesh/tri_mesh.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace uvbrush::io {

/// Parses `{"adjust": [face ids], "fixed": [face ids]}` (0-based ids of the input mesh as loaded;
/// either key may be missing, no other keys allowed). Duplicates are dropped. Throws IoError on
/// malformed JSON, unknown keys, or non-integer ids (the message names the problem).
RegionSets parse_selection_json(const std::string& text, const std::string& name = "<selection>");
RegionSets read_selection(const std::string& path);
/// The same from a parsed JSON value: it walks only the two id arrays (never serialises), so a
/// deeply nested value is refused, not recursed into.
RegionSets selection_from_json(const nlohmann::json& j, const std::string& name = "<selection>");
/// The selection file format written back (sorted ids).
std::string selection_json(const RegionSets& sets);

/// Reads a libigl .dmat of one integer label per vertex (header "1 N" or "N 1", then N values):
/// throws IoError when malformed or when N differs from `n_vertices`.
std::vector<int> read_vertex_labels(const std::string& path, int n_vertices);
/// Faces whose three vertices all carry one of the labels, into adjust / fixed.
RegionSets sets_from_vertex_labels(const TriMesh& mesh, const std::vector<int>& labels,
                                   const std::vector<int>& adjust_labels, const std::vector<int>& fixed_labels);

}  // namespace uvbrush::io
