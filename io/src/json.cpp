#include "uvbrush/io/json.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/geometry.h"

namespace uvbrush::io {

nlohmann::json to_json(const UvMetrics& m) {
  return {{"faces", m.faces},
          {"L2_stretch", m.l2_stretch},
          {"Linf_stretch", m.linf_stretch},
          {"flipped", m.flipped},
          {"degenerate_uv", m.degenerate_uv},
          {"edge_distortion", m.edge_distortion},
          {"angle_distortion", m.angle_distortion},
          {"area_distortion", m.area_distortion},
          {"mips", m.mips}};
}

nlohmann::json repairs_json(const RepairResult& r) {
  nlohmann::json a = nlohmann::json::array();
  for (const RepairRecord& x : r.records)
    a.push_back({{"kind", x.kind}, {"count", x.count}, {"where", x.where}, {"vertices_added", x.vertices_added}, {"message", x.message}});
  return a;
}

nlohmann::json vertex_list_json(int input_vertices, const RepairResult& r, const ParamResult& map) {
  const int copies = r.mesh.n_vertices() - input_vertices;
  return {{"input", input_vertices},
          {"repair_copies", copies},
          {"inserted", map.mesh.n_vertices() - r.mesh.n_vertices()},
          {"first_appended", input_vertices}};
}

nlohmann::json to_json(const RegionReport& r) {
  return {{"faces", r.faces},
          {"L2_stretch", r.l2_stretch},
          {"density_before", r.density_before},
          {"density_after", r.density_after},
          {"max_uv_change", r.max_uv_change}};
}

nlohmann::json to_json(const AssistResult& r, const ParamResult& initial) {
  nlohmann::json j = to_json(r.metrics);
  j["iterations"] = r.iterations;
  j["global_steps"] = r.global_steps;
  j["initial"] = to_json(initial.metrics);
  if (initial.was_cut && initial.cut.cut_edges > 0)  // the initial map's cut and what became of the seam controls (unknown for an adopted map)
    j["cut"] = {{"cut_edges", initial.cut.cut_edges},       {"avoided_cut", initial.cut.avoided_cut},
                {"seams_honoured", initial.cut.seams_honoured}, {"seams_refused", initial.cut.seams_refused},
                {"avoid_soft", initial.options.cut.avoid_soft}};
  j["weighted_L2_before"] = r.weighted_before;
  j["weighted_L2_after"] = r.weighted_after;
  j["adjust"] = to_json(r.adjust);
  j["fixed"] = to_json(r.fixed);
  j["max_fixed_uv_change"] = r.fixed.max_uv_change;
  j["density_ratio"] = r.ratio.whole;  // R_a density / the rest's
  if (r.ratio.requested > 0 || !r.ratio.groups.empty()) {
    j["adjust_ratio"] = {{"requested", r.ratio.requested}, {"achieved", r.ratio.achieved}, {"strength", r.ratio.strength},
                         {"solves", r.ratio.solves}, {"met", r.ratio.met}};
    if (!r.ratio.groups.empty()) {  // per named group, then "adjust" (R_a in no group)
      nlohmann::json g = nlohmann::json::array();
      for (const GroupRatioReport& x : r.ratio.groups)
        g.push_back({{"name", x.name}, {"faces", x.faces}, {"requested", x.requested}, {"achieved", x.achieved},
                     {"strength", x.strength}, {"met", x.met}});
      j["adjust_ratio"]["groups"] = std::move(g);
    }
  }
  j["assist_ms"] = r.time_ms;
  return j;
}

nlohmann::json to_json(const AssistResult& r, const ParamResult& initial, const AssistOptions& o) {
  nlohmann::json j = to_json(r, initial);
  j["solver"] = o.solver == AssistSolver::Descent ? "descent" : "spring";
  j["strength"] = r.ratio.requested > 0 ? r.ratio.strength : o.strength;  // what the map was solved with
  j["options"] = to_json(o);
  j["warnings"] = r.warnings;
  return j;
}

nlohmann::json to_json(const HausdorffResult& r) {
  return {{"max", r.max},
          {"mean", r.mean},
          {"rms", r.rms},
          {"a_to_b_max", r.a_to_b.max},
          {"a_to_b_mean", r.a_to_b.mean},
          {"b_to_a_max", r.b_to_a.max},
          {"b_to_a_mean", r.b_to_a.mean},
          {"diag", r.diag},
          {"max_pct_diag", 100 * r.max / r.diag},
          {"mean_pct_diag", 100 * r.mean / r.diag},
          {"samples_a", r.a_to_b.samples},
          {"samples_b", r.b_to_a.samples}};
}

nlohmann::json to_json(const TriMesh& mesh, const MeshReport& r) {
  nlohmann::json j;
  j["vertices"] = mesh.n_vertices();
  j["faces"] = mesh.n_faces();
  j["components"] = r.components;
  j["boundary_loops"] = r.boundary_loops ? nlohmann::json(*r.boundary_loops) : nlohmann::json(nullptr);
  j["genus"] = r.genus ? nlohmann::json(*r.genus) : nlohmann::json(nullptr);
  j["euler_characteristic"] = r.euler_characteristic ? nlohmann::json(*r.euler_characteristic) : nlohmann::json(nullptr);
  j["manifold"] = r.manifold;
  j["bbox_diagonal"] = bbox_diagonal(mesh);
  nlohmann::json problems = nlohmann::json::array();
  for (const MeshProblem& p : r.problems) problems.push_back(p.message);
  j["problems"] = problems;
  return j;
}

}  // namespace uvbrush::io

namespace uvbrush::io {
namespace {

using json = nlohmann::json;

// Reads the value of `key` when present, with the JSON type checked; the message names the key.
template <class T>
void take(const json& j, const char* key, T& out) {
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) throw InvalidOption(std::string(key) + ": must be true or false");
    out = v.get<bool>();
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) throw InvalidOption(std::string(key) + ": must be a string");
    out = v.get<std::string>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!v.is_number()) throw InvalidOption(std::string(key) + ": must be a number");
    const double d = v.get<double>();
    if (d != std::floor(d)) throw InvalidOption(std::string(key) + ": must be an integer");
    // Strict below 2^63 / 2^64: those maxima round up as doubles.
    const double hi = static_cast<double>(std::numeric_limits<T>::max());
    if (!(d >= static_cast<double>(std::numeric_limits<T>::lowest()) && (sizeof(T) >= 8 ? d < hi : d <= hi)))
      throw InvalidOption(std::string(key) + ": " + v.dump() + " is out of range");
    out = static_cast<T>(d);
  } else {
    if (!v.is_number()) throw InvalidOption(std::string(key) + ": must be a number");
    out = v.get<double>();
  }
}

void only_keys(const json& j, std::initializer_list<const char*> keys, const char* what) {
  if (!j.is_object()) throw InvalidOption(std::string(what) + ": options must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::none_of(keys.begin(), keys.end(), [&](const char* k) { return it.key() == k; })) {
      std::string list;
      for (const char* k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
      throw InvalidOption(std::string(what) + ": unknown key '" + it.key() + "' (known: " + list + ")");
    }
}

// Enumerations by name; unknown names are option errors.
template <class F>
auto parse_as_option(F&& parse, const std::string& s) {
  try {
    return parse(s);
  } catch (const InvalidOption&) {
    throw;
  } catch (const InvalidInput& e) {
    throw InvalidOption(e.what());
  }
}

const char* augment_name(int a) { return a < 0 ? "auto" : a > 0 ? "on" : "off"; }

}  // namespace

json to_json(const ParamResult& r, const ParamOptions& o) {
  json j = to_json(r.metrics);
  j["method"] = to_string(o.method);
  j["domain"] = to_string(o.domain);
  j["iterations"] = r.iterations;
  j["l2_history"] = r.l2_history;
  j["polish_steps"] = r.polish_steps;
  j["l2_before_polish"] = r.charts.empty() ? json(r.l2_before_polish) : json(nullptr);  // an atlas: per part
  j["chords_on_a_side"] = r.chords_on_a_side;
  j["stage_ms"] = r.time_ms;
  j["uv_count"] = r.uv.uv.rows();
  j["was_cut"] = r.was_cut;
  j["grid"] = o.grid;
  j["grid_intervals"] = r.grid_intervals;
  j["inserted_vertices"] = r.inserted_vertices;
  if (!r.was_cut || !r.charts.empty()) {  // not cut, or an atlas (each chart says its cut): the keys are null
    for (const char* k : {"cut_edges", "cut_percent", "initial_cut", "cut_nodes", "cut_paths", "augment_iterations", "straightened_paths",
                          "tightened_paths", "augment_l2", "augment_coarse_faces", "avoided_cut", "seams_honoured", "seams_refused"})
      j[k] = nullptr;
  } else if (r.was_cut) {
    j["cut_edges"] = r.cut.cut_edges;
    j["cut_percent"] = r.cut.cut_percent;
    j["initial_cut"] = to_string(r.cut.initial);
    j["cut_nodes"] = r.cut.cut_nodes;
    j["cut_paths"] = r.cut.cut_paths;
    j["augment_iterations"] = r.cut.augment_iterations;
    j["straightened_paths"] = r.cut.straightened_paths;
    j["tightened_paths"] = r.cut.tightened_paths;
    j["augment_l2"] = r.cut.augment_l2;
    j["augment_coarse_faces"] = r.cut.augment_coarse_faces;
    j["avoided_cut"] = r.cut.avoided_cut;
    j["seams_honoured"] = r.cut.seams_honoured;
    j["seams_refused"] = r.cut.seams_refused;
  }
  j["parts"] = r.charts.empty() ? 1 : static_cast<int>(r.charts.size());
  if (r.charts.empty()) {
    j["charts"] = nullptr;
    j["packing_efficiency"] = nullptr;
  } else {
    json charts = json::array();
    for (const ChartReport& c : r.charts) {
      json cj = to_json(c.metrics);
      cj["faces"] = c.faces;
      cj["vertices"] = c.vertices;
      cj["first_face"] = c.first_face;
      cj["genus"] = c.genus ? json(*c.genus) : json(nullptr);
      cj["boundary_loops"] = c.boundary_loops;
      cj["was_cut"] = c.was_cut;
      cj["domain"] = to_string(c.domain);
      cj["cut_percent"] = c.was_cut ? json(c.cut_percent) : json(nullptr);
      cj["inserted_vertices"] = c.inserted_vertices;
      cj["uv_box"] = {c.lo.x(), c.lo.y(), c.hi.x(), c.hi.y()};
      cj["scale"] = c.scale;
      cj["area_share"] = c.area_share;
      cj["uv_share"] = c.uv_share;
      charts.push_back(cj);
    }
    j["charts"] = charts;
    j["packing_efficiency"] = r.packing_efficiency;
  }
  j["options"] = to_json(o);
  return j;
}

json to_json(const RemeshReport& r) {
  const RemeshResult& m = r.remesh;
  const MeshReport& c = r.check;
  auto opt = [](const std::optional<int>& v) { return v ? json(*v) : json(nullptr); };
  json j{{"map", to_string(r.slot)},
         {"n", r.n},
         {"grid", r.n},
         {"fit", to_string(r.fit)},
         {"requantized", r.fit == GridFit::Requantize},
         {"max_uv_displacement", r.max_uv_displacement},
         {"moved_nodes", r.moved_nodes},
         {"requantized_by", r.requantized_by.empty() ? nlohmann::json() : nlohmann::json(r.requantized_by)},
         {"raw_vertices", m.raw.n_vertices()},
         {"raw_faces", m.raw.n_faces()},
         {"vertices", m.stitched.n_vertices()},
         {"faces", m.stitched.n_faces()},
         {"dropped_faces", m.dropped_faces},
         {"tips", m.tips},
         {"fallback_samples", m.image.fallback_samples},
         {"manifold", c.manifold},
         {"components", c.components},
         {"boundary_loops", opt(c.boundary_loops)},
         {"genus", opt(c.genus)},
         {"input_genus", opt(r.input_genus)},
         {"adjust_faces", r.adjust_faces},
         {"topology_kept", r.topology_kept},
         {"warnings", r.warnings}};
  json problems = json::array();
  for (const auto& p : c.problems) problems.push_back(p.message);
  j["problems"] = problems;
  if (r.hausdorff) j["hausdorff"] = to_json(*r.hausdorff);
  if (r.hausdorff_adjust)
    j["hausdorff_adjust"] = {{"max", r.hausdorff_adjust->a_to_b.max},
                             {"mean", r.hausdorff_adjust->a_to_b.mean},
                             {"rms", r.hausdorff_adjust->a_to_b.rms}};
  j["time_ms"] = r.time_ms.count("total") ? r.time_ms.at("total") : 0.0;
  j["stage_ms"] = r.time_ms;
  j["options"] = to_json(r.options);
  return j;
}

json to_json(const GridSupport& g) {
  return {{"quantum", g.quantum}, {"min_grid", g.min_grid}, {"max_grid", g.max_grid}, {"suggested", g.suggested()}};
}

std::vector<std::array<int, 2>> vertex_pairs(const json& list, const std::string& key) {
  const auto bad = [&] { return InvalidOption(key + ": must be a list of [vertex, vertex] pairs"); };
  if (!list.is_array()) throw bad();
  std::vector<std::array<int, 2>> out;
  out.reserve(list.size());
  for (const json& p : list) {
    if (!p.is_array() || p.size() != 2 || !p[0].is_number_integer() || !p[1].is_number_integer()) throw bad();
    const auto a = p[0].get<long long>(), b = p[1].get<long long>();
    if (a < 0 || b < 0 || a > std::numeric_limits<int>::max() || b > std::numeric_limits<int>::max()) throw bad();
    out.push_back({static_cast<int>(a), static_cast<int>(b)});
  }
  return out;
}

json to_json(const ParamOptions& o) {
  return {{"domain", to_string(o.domain)},
          {"method", to_string(o.method)},
          {"grid", o.grid},
          {"max_iterations", o.stretch.max_iterations},
          {"eta", o.stretch.eta},
          {"damping", o.stretch.damping},
          {"damping_min_gain", o.stretch.damping_min_gain},
          {"tolerance", o.stretch.relative_tolerance},
          {"polish_steps", o.stretch.polish_steps},
          {"start", to_string(o.stretch.start)},
          {"lu", to_string(o.stretch.backend)},
          {"corner_candidates", o.corner_candidates},
          {"insert", o.allow_insertion},
          {"augment", augment_name(o.cut.augment)},
          {"max_augment", o.cut.max_augment},
          {"augment_rounds", o.cut.circle_rounds},
          {"coarse_above", o.cut.coarse_above},
          {"coarse_faces", o.cut.coarse_faces},
          {"initial_cut", to_string(o.cut.initial)},
          {"loop_bases", o.cut.loop_bases},
          {"homology_bases", o.cut.homology_bases},
          {"tighten_steps", o.cut.tighten_steps},
          {"avoid_soft", o.cut.avoid_soft},
          {"avoid_edges", o.cut.avoid_edges},
          {"seams", o.cut.seams},
          {"texture_size", o.pack.texture_size},
          {"gutter", o.pack.gutter_texels}};
}

ParamOptions param_options_from_json(const json& j, ParamOptions o) {
  only_keys(j, {"domain", "method", "grid", "max_iterations", "eta", "damping", "damping_min_gain", "tolerance", "polish_steps", "start", "lu",
                "corner_candidates", "insert", "augment", "max_augment", "augment_rounds", "coarse_above", "coarse_faces", "initial_cut", "loop_bases", "homology_bases", "tighten_steps", "avoid_soft", "avoid_edges", "seams", "texture_size", "gutter"},
            "map options");
  std::string s;
  if (j.contains("avoid_edges")) o.cut.avoid_edges = vertex_pairs(j["avoid_edges"], "avoid_edges");
  if (j.contains("seams")) o.cut.seams = vertex_pairs(j["seams"], "seams");
  if (j.contains("domain")) take(j, "domain", s), o.domain = parse_as_option(parse_domain, s);
  if (j.contains("method")) take(j, "method", s), o.method = parse_as_option(parse_method, s);
  if (j.contains("start")) take(j, "start", s), o.stretch.start = parse_as_option(parse_weight_kind, s);
  if (j.contains("lu")) take(j, "lu", s), o.stretch.backend = parse_as_option(parse_lu_backend, s);
  if (j.contains("initial_cut")) take(j, "initial_cut", s), o.cut.initial = parse_as_option(parse_initial_cut, s);
  take(j, "loop_bases", o.cut.loop_bases);
  take(j, "homology_bases", o.cut.homology_bases);
  take(j, "tighten_steps", o.cut.tighten_steps);
  take(j, "avoid_soft", o.cut.avoid_soft);
  if (j.contains("augment")) {
    take(j, "augment", s);
    if (s != "auto" && s != "on" && s != "off") throw InvalidOption("augment: '" + s + "' is not auto, on or off");
    o.cut.augment = s == "auto" ? -1 : s == "on" ? 1 : 0;
  }
  take(j, "grid", o.grid);
  take(j, "max_iterations", o.stretch.max_iterations);
  take(j, "eta", o.stretch.eta);
  take(j, "damping", o.stretch.damping);
  take(j, "damping_min_gain", o.stretch.damping_min_gain);
  take(j, "tolerance", o.stretch.relative_tolerance);
  take(j, "polish_steps", o.stretch.polish_steps);
  take(j, "corner_candidates", o.corner_candidates);
  take(j, "insert", o.allow_insertion);
  take(j, "max_augment", o.cut.max_augment);
  take(j, "augment_rounds", o.cut.circle_rounds);
  take(j, "coarse_above", o.cut.coarse_above);
  take(j, "coarse_faces", o.cut.coarse_faces);
  take(j, "texture_size", o.pack.texture_size);
  take(j, "gutter", o.pack.gutter_texels);
  check_options(o);
  return o;
}

json to_json(const AssistOptions& o) {
  return {{"solver", o.solver == AssistSolver::Descent ? "descent" : "spring"},
          {"strength", o.strength},
          {"sweeps", o.descent.max_sweeps},
          {"global_steps", o.descent.global_steps},
          {"direction", o.descent.gradient_direction ? "gradient" : "random"},
          {"seed", o.descent.seed},
          {"spring_eta", o.spring.eta},
          {"spring_iterations", o.spring.max_iterations},
          {"adjust_ratio", o.adjust_ratio}};
}

AssistOptions assist_options_from_json(const json& j, AssistOptions o) {
  only_keys(j, {"solver", "strength", "sweeps", "global_steps", "direction", "seed", "spring_eta", "spring_iterations", "adjust_ratio"},
            "assist options");
  take(j, "adjust_ratio", o.adjust_ratio);
  std::string s;
  if (j.contains("solver")) take(j, "solver", s), o.solver = parse_as_option(parse_assist_solver, s);
  if (j.contains("direction")) {
    take(j, "direction", s);
    if (s != "gradient" && s != "random") throw InvalidOption("direction: '" + s + "' is not gradient or random");
    o.descent.gradient_direction = s == "gradient";
  }
  take(j, "strength", o.strength);
  take(j, "sweeps", o.descent.max_sweeps);
  take(j, "global_steps", o.descent.global_steps);
  take(j, "seed", o.descent.seed);
  take(j, "spring_eta", o.spring.eta);
  take(j, "spring_iterations", o.spring.max_iterations);
  check_options(o);
  return o;
}

json to_json(const RemeshOptions& o) {
  return {{"grid", o.grid}, {"evaluate", o.evaluate}, {"samples", o.hausdorff.samples}, {"seed", o.hausdorff.seed}};
}

RemeshOptions remesh_options_from_json(const json& j, RemeshOptions o) {
  only_keys(j, {"grid", "evaluate", "samples", "seed"}, "remesh options");
  take(j, "grid", o.grid);
  take(j, "evaluate", o.evaluate);
  take(j, "samples", o.hausdorff.samples);
  take(j, "seed", o.hausdorff.seed);
  check_options(o);
  return o;
}

json to_json(const PipelineOptions& o) {
  json solvers = json::array();
  for (AssistSolver s : o.solvers) solvers.push_back(s == AssistSolver::Descent ? "descent" : "spring");
  return {{"map", to_json(o.map)}, {"assist", to_json(o.assist)}, {"solvers", solvers}, {"grids", o.grids}, {"remesh", to_json(o.remesh)}};
}

PipelineOptions pipeline_options_from_json(const json& j, PipelineOptions o) {
  only_keys(j, {"map", "assist", "solvers", "grids", "remesh"}, "pipeline options");
  if (j.contains("map")) o.map = param_options_from_json(j["map"], o.map);
  if (j.contains("assist")) o.assist = assist_options_from_json(j["assist"], o.assist);
  if (j.contains("remesh")) o.remesh = remesh_options_from_json(j["remesh"], o.remesh);
  if (j.contains("solvers")) {
    if (!j["solvers"].is_array()) throw InvalidOption("solvers: must be a list of descent / spring");
    o.solvers.clear();
    for (const json& s : j["solvers"]) {
      if (!s.is_string()) throw InvalidOption("solvers: must be a list of descent / spring");
      o.solvers.push_back(parse_as_option(parse_assist_solver, s.get<std::string>()));
    }
  }
  if (j.contains("grids")) {
    if (!j["grids"].is_array()) throw InvalidOption("grids: must be a list of sizes");
    o.grids.clear();
    for (const json& g : j["grids"]) {
      if (!g.is_number_integer() || g.get<double>() < kMinGrid || g.get<double>() > kMaxGrid)
        throw InvalidOption("grids: must be a list of integer sizes in [" + std::to_string(kMinGrid) + ", " + std::to_string(kMaxGrid) + "]");
      o.grids.push_back(g.get<int>());
    }
  }
  check_options(o);
  return o;
}

json parse_json_limited(const std::string& text, const std::string& name) {
  struct TooDeep {};
  const json::parser_callback_t guard = [](int depth, json::parse_event_t, json&) {
    if (depth > kMaxJsonDepth) throw TooDeep{};
    return true;
  };
  try {
    json j = json::parse(text, guard, false);
    if (j.is_discarded()) throw IoError(name + ": malformed JSON");
    return j;
  } catch (const TooDeep&) {
    throw IoError(name + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  }
}

void check_json_depth(std::string_view text, const std::string& name) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) throw IoError(name + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

const char* error_type(const std::exception& e) {
  if (dynamic_cast<const InvalidOption*>(&e)) return "usage";
  if (dynamic_cast<const InvalidInput*>(&e)) return "invalid_input";
  if (dynamic_cast<const IoError*>(&e)) return "io_error";
  if (dynamic_cast<const SolverFailure*>(&e)) return "solver_failure";
  if (dynamic_cast<const std::bad_alloc*>(&e)) return "out_of_memory";
  return "internal";
}

Hint error_hint(const std::exception& e) {
  if (const auto* i = dynamic_cast<const InvalidInput*>(&e)) return i->hint;
  if (const auto* s = dynamic_cast<const SolverFailure*>(&e)) return s->hint;
  return Hint::None;
}

}  // namespace uvbrush::io
