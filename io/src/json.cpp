#include "uvbrush/io/json.h"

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
  j["initial"] = to_json(initial.metrics);
  j["weighted_L2_before"] = r.weighted_before;
  j["weighted_L2_after"] = r.weighted_after;
  j["adjust"] = to_json(r.adjust);
  j["fixed"] = to_json(r.fixed);
  j["max_fixed_uv_change"] = r.fixed.max_uv_change;
  j["assist_ms"] = r.time_ms;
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
