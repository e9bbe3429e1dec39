#include "uvbrush/io/report_html.h"

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace uvbrush::io {
namespace {

using json = nlohmann::json;

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (size_t i = 0; i < in.size(); i += 3) {
    const unsigned a = static_cast<unsigned char>(in[i]);
    const unsigned b = i + 1 < in.size() ? static_cast<unsigned char>(in[i + 1]) : 0;
    const unsigned c = i + 2 < in.size() ? static_cast<unsigned char>(in[i + 2]) : 0;
    out += t[a >> 2];
    out += t[((a & 3) << 4) | (b >> 4)];
    out += i + 1 < in.size() ? t[((b & 15) << 2) | (c >> 6)] : '=';
    out += i + 2 < in.size() ? t[c & 63] : '=';
  }
  return out;
}

std::string fmt(const json& x, int prec = 4) {
  if (!x.is_number()) return x.is_null() ? "" : x.dump();
  std::ostringstream s;
  s << std::setprecision(prec) << x.get<double>();
  return s.str();
}

}  // namespace

json thesis_reference(const std::string& name) {
  if (name.find("fandisk") != std::string::npos)
    return {{"L2_init", 1.257}, {"L2_user", 2.468}, {"edge", 0.519}, {"angle", 0.428}, {"area", 0.216},
            {"hausdorff", {{"23", {2.479, 0.152, 2.414, 0.167}}, {"32", {1.593, 0.084, 1.756, 0.100}},
                           {"45", {1.189, 0.041, 1.311, 0.055}}, {"64", {0.840, 0.021, 1.003, 0.029}}}}};
  if (name.find("cube") != std::string::npos)
    return {{"L2_init", 1.191}, {"L2_user", 2.043},
            {"hausdorff", {{"23", {0.059, 0.003, 0.059, 0.001}}, {"32", {0.051, 0.002, 0.053, 0.0007}},
                           {"45", {0.046, 0.0008, 0.051, 0.0004}}, {"64", {0.036, 0.0004, 0.045, 0.0003}}}}};
  return nullptr;
}

std::string report_html(const json& report, const std::vector<std::pair<std::string, std::string>>& pictures) {
  const json& th = report["thesis"];
  const json& maps = report["maps"];
  const json& remeshes = report["remeshes"];
  const std::string name = report["input"].value("name", "mesh");
  const std::vector<int> grids = report["grids"].get<std::vector<int>>();
  const int n_pics = grids.empty() ? 0 : *std::max_element(grids.begin(), grids.end());
  std::ostringstream h;
  h << "<!doctype html><html><head><meta charset='utf-8'><title>uvbrush report: " << name
    << "</title><style>body{font-family:sans-serif;margin:24px}table{border-collapse:collapse;margin:8px 0 20px}"
       "td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}.t{color:#777}"
       "figure{display:inline-block;margin:6px}figcaption{font-size:13px;text-align:center}</style></head><body>";
  h << "<h1>uvbrush report: " << name << "</h1><p>" << report["input"]["vertices"] << " vertices, " << report["input"]["faces"]
    << " faces; R_a " << report["regions"]["adjust"] << " faces, R_f " << report["regions"]["fixed"] << " faces; total "
    << fmt(report["time_s"], 3) << " s; " << report.value("initial_maps", 1) << " initial map for every grid size.";
  if (report.contains("cut"))
    h << " Cut: " << fmt(report["cut"]["cut_percent"]) << "% of the edge length, " << report["cut"]["augment_iterations"]
      << " augmentation steps.";
  h << " Thesis values in grey where the thesis has the model.</p>";
  h << "<h2>Initial map (Table 4.2)</h2><table><tr><th>map</th><th>L2</th><th>L&infin;</th><th>edge err</th><th>angle "
       "err</th><th>area err</th><th>flips</th></tr>";
  for (auto it = maps.begin(); it != maps.end(); ++it) {
    const auto& m = it.value();
    h << "<tr><td>" << it.key() << "</td><td>" << fmt(m["L2_stretch"]) << "</td><td>" << fmt(m["Linf_stretch"]) << "</td><td>"
      << fmt(m["edge_distortion"]) << "</td><td>" << fmt(m["angle_distortion"]) << "</td><td>" << fmt(m["area_distortion"])
      << "</td><td>" << m["flipped"] << "</td></tr>";
  }
  if (th.is_object() && th.contains("edge"))
    h << "<tr class=t><td>thesis initial</td><td>" << th["L2_init"] << "</td><td></td><td>" << th["edge"] << "</td><td>"
      << th["angle"] << "</td><td>" << th["area"] << "</td><td></td></tr>";
  h << "</table>";
  h << "<h2>Initial vs assisted (Table 4.3), remesh " << n_pics << "&times;" << n_pics
    << "</h2><table><tr><th>map</th><th>L2</th><th>R_a density</th><th>H max</th><th>H mean</th><th>H mean on "
       "R_a</th><th>remesh F</th><th>closed manifold, genus</th></tr>";
  auto h_cell = [](const json& j, const char* which, const char* key) {
    return j.contains(which) ? fmt(j[which][key]) : std::string("");
  };
  for (const auto& j : remeshes) {
    if (j["n"] != n_pics) continue;
    const std::string m = j["map"];
    h << "<tr><td>" << m << "</td><td>" << fmt(maps[m]["L2_stretch"]) << "</td><td>"
      << (maps[m].contains("adjust") ? fmt(maps[m]["adjust"]["density_after"]) : std::string("")) << "</td><td>"
      << h_cell(j, "hausdorff", "max") << "</td><td>" << h_cell(j, "hausdorff", "mean") << "</td><td>"
      << h_cell(j, "hausdorff_adjust", "mean") << "</td><td>" << j["faces"] << "</td><td>"
      << (j["manifold"].get<bool>() && j["boundary_loops"] == 0 ? "yes" : "no") << ", " << j["genus"] << "</td></tr>";
  }
  if (th.is_object())
    h << "<tr class=t><td>thesis init / user</td><td>" << th["L2_init"] << " / " << th["L2_user"] << "</td><td></td><td>"
      << th["hausdorff"]["64"][0] << " / " << th["hausdorff"]["64"][2] << "</td><td>" << th["hausdorff"]["64"][1] << " / "
      << th["hausdorff"]["64"][3] << "</td><td></td><td></td><td></td></tr>";
  h << "</table><h2>Hausdorff distance vs resolution (Tables 4.5 / 4.6)</h2><table><tr><th>n</th><th>faces</th><th>max UV "
       "shift</th>";
  std::vector<std::string> labels;
  for (auto it = maps.begin(); it != maps.end(); ++it) labels.push_back(it.key());
  std::stable_partition(labels.begin(), labels.end(), [](const std::string& l) { return l == "initial"; });
  for (const auto& l : labels) h << "<th>" << l << " max</th><th>" << l << " mean</th><th>" << l << " mean R_a</th>";
  if (th.is_object()) h << "<th class=t>thesis max init/user</th><th class=t>thesis mean init/user</th>";
  h << "</tr>";
  for (int n : grids) {
    double shift = 0;
    for (const auto& j : remeshes)
      if (j["n"] == n) shift = std::max(shift, j.value("max_uv_displacement", 0.0));
    h << "<tr><td>" << n << "</td><td>" << 2 * (n - 1) * (n - 1) << "</td><td>" << fmt(shift) << "</td>";
    for (const auto& l : labels)
      for (const auto& j : remeshes)
        if (j["n"] == n && j["map"] == l)
          h << "<td>" << h_cell(j, "hausdorff", "max") << "</td><td>" << h_cell(j, "hausdorff", "mean") << "</td><td>"
            << h_cell(j, "hausdorff_adjust", "mean") << "</td>";
    const std::string key = std::to_string(n);
    if (th.is_object() && th["hausdorff"].contains(key))
      h << "<td class=t>" << th["hausdorff"][key][0] << " / " << th["hausdorff"][key][2] << "</td><td class=t>"
        << th["hausdorff"][key][1] << " / " << th["hausdorff"][key][3] << "</td>";
    h << "</tr>";
  }
  h << "</table><p>Distances in model units; the bounding-box diagonal is " << fmt(report["input"]["bbox_diagonal"])
    << ". &ldquo;mean&rdquo; is the larger one-sided area-weighted mean; &ldquo;mean R_a&rdquo; samples only the original's "
       "R_a faces; &ldquo;max UV shift&rdquo; is the re-quantization's largest UV move for that size (for a spring map: the spring re-solved on the re-quantised initial map, against the map itself).</p>";
  h << "<h2>Pictures</h2>";
  for (const auto& [caption, file] : pictures) {
    std::ifstream f(file, std::ios::binary);
    std::ostringstream ss;
    ss << f.rdbuf();
    h << "<figure><img src='data:image/png;base64," << base64(ss.str()) << "' width=400><figcaption>" << caption
      << "</figcaption></figure>";
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace uvbrush::io
