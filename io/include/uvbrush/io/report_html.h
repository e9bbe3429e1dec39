#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace uvbrush::io {

/// The seed thesis's numbers for the models it shares with uvbrush's shared meshes (Tables 4.2,
/// 4.3, 4.5, 4.6), by mesh name (fandisk, cube); null for others.
nlohmann::json thesis_reference(const std::string& name);

/// A self-contained HTML report of `uvbrush run`'s report.json (tables in the layout of the
/// thesis's Tables 4.2, 4.3 and 4.5/4.6) with the PNG pictures (caption, file path) inlined.
std::string report_html(const nlohmann::json& report, const std::vector<std::pair<std::string, std::string>>& pictures);

}  // namespace uvbrush::io
