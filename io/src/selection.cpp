#include "uvbrush/io/selection.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "uvbrush/errors.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"

namespace uvbrush::io {
namespace {

std::string slurp(const std::string& path) { return read_input_file(path); }

std::vector<int> ids(const nlohmann::json& j, const std::string& key, const std::string& name) {
  if (!j.is_array()) throw IoError(name + ": \"" + key + "\" must be an array of face ids");
  std::vector<int> out;
  out.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    const auto& x = j[i];
    if (!x.is_number_integer()) throw IoError(name + ": \"" + key + "\"[" + std::to_string(i) + "] is not an integer face id");
    if (x.is_number_unsigned() && x.get<unsigned long long>() > 2147483647ULL)  // 2^64 - 1 is not "-1"
      throw InvalidInput("selection: " + key + " face id " + std::to_string(x.get<unsigned long long>()) +
                         " out of range (face ids are below 2^31)");
    const auto v = x.get<long long>();
    if (v < 0 || v > 2147483647LL)
      throw InvalidInput("selection: " + key + " face id " + std::to_string(v) + " out of range (face ids are in [0, 2^31))");
    out.push_back(static_cast<int>(v));
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// "groups": [{"name": "logo", "faces": [...], "adjust_ratio": 3}, ...]: named parts of R_a.
std::vector<AdjustGroup> groups(const nlohmann::json& j, const std::string& name) {
  if (!j.is_array()) throw IoError(name + ": \"groups\" must be an array of {\"name\", \"faces\", \"adjust_ratio\"} objects");
  std::vector<AdjustGroup> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string at = "groups[" + std::to_string(i) + "]";
    const auto& g = j[i];
    if (!g.is_object()) throw IoError(name + ": " + at + " must be an object {\"name\", \"faces\", \"adjust_ratio\"}");
    AdjustGroup a;
    bool has_faces = false;
    for (auto it = g.begin(); it != g.end(); ++it) {
      if (it.key() == "name") {
        if (!it.value().is_string()) throw IoError(name + ": " + at + ".name must be a string");
        a.name = it.value().get<std::string>();
        check_group_name(a.name);
      } else if (it.key() == "faces") {
        a.faces = ids(it.value(), at + ".faces", name);
        has_faces = true;
      } else if (it.key() == "adjust_ratio") {
        if (!it.value().is_number() || !(it.value().get<double>() > 1 || it.value().get<double>() == 0))
          throw IoError(name + ": " + at + ".adjust_ratio must be a number above 1 (or 0: no target)");
        a.adjust_ratio = it.value().get<double>();
      } else {
        throw IoError(name + ": unknown key \"" + it.key() + "\" in " + at + " (expected name, faces, adjust_ratio)");
      }
    }
    if (!has_faces) throw IoError(name + ": " + at + " has no \"faces\"");
    if (a.name.empty()) throw IoError(name + ": " + at + " has no \"name\"");
    for (const AdjustGroup& b : out)
      if (b.name == a.name) throw IoError(name + ": two groups are named \"" + a.name + "\"");
    out.push_back(std::move(a));
  }
  return out;
}

}  // namespace

RegionSets parse_selection_json(const std::string& text, const std::string& name) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text, [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
      if (depth > kMaxJsonDepth) throw IoError("selection: JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      return true;
    });
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for 6e6666
    throw IoError(name + ": malformed JSON (" + std::string(e.what()).substr(0, 160) + ")");
  }
  return selection_from_json(j, name);
}

RegionSets selection_from_json(const nlohmann::json& j, const std::string& name) {
  if (!j.is_object()) throw IoError(name + ": expected an object {\"adjust\": [...], \"fixed\": [...]}");
  RegionSets s;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "adjust") s.adjust = ids(it.value(), "adjust", name);
    else if (it.key() == "fixed") s.fixed = ids(it.value(), "fixed", name);
    else if (it.key() == "no_seam") s.no_seam = ids(it.value(), "no_seam", name);
    else if (it.key() == "seams") {
      try {
        s.seams = vertex_pairs(it.value(), "seams");
      } catch (const InvalidInput& e) {
        throw IoError(name + ": " + e.what());
      }
    } else if (it.key() == "adjust_ratio") {
      if (!it.value().is_number() || !(it.value().get<double>() > 1))
        throw IoError(name + ": \"adjust_ratio\" must be a number above 1");
      s.adjust_ratio = it.value().get<double>();
    } else if (it.key() == "groups") {
      s.groups = groups(it.value(), name);
    } else if (it.key() == "seams_avoid_adjust") {
      if (!it.value().is_boolean()) throw IoError(name + ": \"seams_avoid_adjust\" must be true or false");
      s.seams_avoid_adjust = it.value().get<bool>();
    } else {
      throw IoError(name + ": unknown key \"" + it.key() + "\" (expected adjust, fixed, groups, seams, no_seam, seams_avoid_adjust, adjust_ratio)");
    }
  }
  if (!s.groups.empty()) {  // a group's faces are R_a faces: "adjust" lists every R_a face
    for (const AdjustGroup& g : s.groups) s.adjust.insert(s.adjust.end(), g.faces.begin(), g.faces.end());
    std::sort(s.adjust.begin(), s.adjust.end());
    s.adjust.erase(std::unique(s.adjust.begin(), s.adjust.end()), s.adjust.end());
  }
  return s;
}

RegionSets read_selection(const std::string& path) { return parse_selection_json(slurp(path), path); }

std::string selection_json(const RegionSets& sets) {
  nlohmann::json j{{"adjust", sets.adjust}, {"fixed", sets.fixed}};
  if (!sets.seams.empty()) j["seams"] = sets.seams;
  if (!sets.no_seam.empty()) j["no_seam"] = sets.no_seam;
  if (sets.seams_avoid_adjust) j["seams_avoid_adjust"] = true;
  if (sets.adjust_ratio > 0) j["adjust_ratio"] = sets.adjust_ratio;
  if (!sets.groups.empty()) {
    j["groups"] = nlohmann::json::array();
    for (const AdjustGroup& g : sets.groups) {
      nlohmann::json o{{"name", g.name}, {"faces", g.faces}};
      if (g.adjust_ratio > 0) o["adjust_ratio"] = g.adjust_ratio;
      j["groups"].push_back(std::move(o));
    }
  }
  return j.dump() + "\n";
}

std::vector<int> read_vertex_labels(const std::string& path, int n_vertices) {
  std::istringstream in(slurp(path));
  long a = 0, b = 0;
  if (!(in >> a >> b)) throw IoError(path + ": missing .dmat header (two counts)");
  const long n = a == 1 ? b : a;
  if ((a != 1 && b != 1) || n <= 0) throw IoError(path + ": expected a single column of labels, header " + std::to_string(a) + " " + std::to_string(b));
  if (n != n_vertices)
    throw InvalidInput(path + ": has " + std::to_string(n) + " labels for a mesh of " + std::to_string(n_vertices) + " vertices");
  std::vector<int> labels(n);
  for (long i = 0; i < n; ++i) {
    double x;
    if (!(in >> x) || x != std::floor(x) || std::abs(x) > 1e9)
      throw IoError(path + ": label " + std::to_string(i) + " is missing, not an integer or out of range");
    labels[i] = static_cast<int>(x);
  }
  return labels;
}

RegionSets sets_from_vertex_labels(const TriMesh& mesh, const std::vector<int>& labels,
                                   const std::vector<int>& adjust_labels, const std::vector<int>& fixed_labels) {
  RegionSets s;
  auto has = [](const std::vector<int>& set, int x) { return std::find(set.begin(), set.end(), x) != set.end(); };
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const int l = labels[mesh.F(f, 0)];
    if (l != labels[mesh.F(f, 1)] || l != labels[mesh.F(f, 2)]) continue;
    if (has(fixed_labels, l)) s.fixed.push_back(f);
    else if (has(adjust_labels, l)) s.adjust.push_back(f);
  }
  return s;
}

}  // namespace uvbrush::io
