// `uvbrush run` and `uvbrush demo`: the whole pipeline of the seed thesis's chapter 4 on one mesh:
// cut, initial map, assisted map(s), geometry-image remeshes at several sizes, Metro distances
// (also restricted to R_a), pictures, report.json and a self-contained report.html.
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "common.h"
#include "region_args.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/render.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/remesh/geometry_image.h"

namespace uvbrush::cli {
namespace {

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

std::string fmt(double x, int prec = 4) {
  std::ostringstream s;
  s << std::setprecision(prec) << x;
  return s.str();
}

// The seed thesis's numbers for the two models it shares with us (Tables 4.2, 4.3, 4.5, 4.6).
nlohmann::json thesis_reference(const std::string& name) {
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

struct RunArgs {
  std::string path, out = "uvbrush-run", solver;  // solver empty = both
  RegionArgs regions;
  std::vector<int> grids{23, 32, 45, 64};
  bool json = false, pictures = true;
  double strength = 1;
};

int run_pipeline(const RunArgs& a, const TriMesh* generated, const std::string& name) {
  namespace fs = std::filesystem;
  const auto t_start = std::chrono::steady_clock::now();
  fs::create_directories(a.out);
  const bool tty = ::isatty(2);
  auto say = [&](const std::string& s) {
    if (!a.json || tty) std::cerr << "[" << std::fixed << std::setprecision(1)
                                  << std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count() << " s] " << s << "\n";
  };
  io::LoadedMesh generated_mesh;
  if (generated) generated_mesh.mesh = *generated, generated_mesh.format = "generated";
  const Input input = generated ? prepare_input(std::move(generated_mesh)) : load_input(a.path);
  const io::LoadedMesh& in = input.loaded;
  const RepairResult& prepared = input.prepared;
  const TriMesh& mesh = prepared.mesh;
  const RegionSets sets = a.regions.resolve(in, prepared);
  int n_both = 0;
  const std::vector<Region> base_labels = region_labels(sets, mesh.n_faces(), &n_both);
  if (n_both > 0) std::cerr << "uvbrush: " << n_both << " face(s) are in both regions; they are fixed\n";
  const bool has_regions = !sets.adjust.empty() || !sets.fixed.empty();
  std::vector<std::string> solvers;
  if (has_regions) {
    if (a.solver.empty() || a.solver == "descent") solvers.push_back("descent");
    if (a.solver.empty() || a.solver == "spring") solvers.push_back("spring");
  }
  std::vector<int> adjust_faces;
  for (int f = 0; f < mesh.n_faces(); ++f)
    if (base_labels[f] == Region::Adjust) adjust_faces.push_back(f);
  say("mesh " + name + ": " + std::to_string(mesh.n_vertices()) + " V, " + std::to_string(mesh.n_faces()) + " F; R_a " +
      std::to_string(adjust_faces.size()) + " faces, R_f " + std::to_string(sets.fixed.size()) + " faces");

  const Connectivity conn(mesh.F, mesh.n_vertices());
  const bool is_disk = conn.n_components() == 1 && conn.n_boundary_loops() == 1 && conn.euler_characteristic() == 1;
  CutResult cut;
  if (!is_disk) {
    cut = cut_to_disk(mesh, conn);
    say("cut: " + std::to_string(cut.cut_edges) + " edges, " + fmt(cut.cut_percent) + "% of edge length, " +
        std::to_string(cut.augment_iterations) + " augmentation steps");
  }

  nlohmann::json report;
  report["input"] = io::to_json(mesh, prepared.report);
  report["input"]["name"] = name;
  report["regions"] = {{"adjust", adjust_faces.size()}, {"fixed", sets.fixed.size()}};
  if (!is_disk)
    report["cut"] = {{"cut_edges", cut.cut_edges}, {"cut_percent", cut.cut_percent}, {"cut_nodes", cut.cut_nodes},
                     {"augment_iterations", cut.augment_iterations}, {"augment_l2", cut.augment_l2}};
  report["thesis"] = thesis_reference(name);
  nlohmann::json maps = nlohmann::json::object(), remeshes = nlohmann::json::array();
  const int n_pics = *std::max_element(a.grids.begin(), a.grids.end());
  ParamResult pic_initial;
  std::map<std::string, AssistResult> pic_assisted;
  for (int n : a.grids) {
    ParamOptions po;
    po.grid = n;
    const ParamResult initial = parameterize(mesh, po, is_disk ? nullptr : &cut);
    std::vector<Region> labels(initial.mesh.n_faces());
    for (int f = 0; f < initial.mesh.n_faces(); ++f) labels[f] = base_labels[initial.face_parent[f]];
    std::vector<std::pair<std::string, UvMap>> variants{{"initial", initial.uv}};
    nlohmann::json per_map;
    per_map["initial"] = io::to_json(initial.metrics);
    for (const std::string& s : solvers) {
      AssistOptions ao;
      ao.solver = parse_assist_solver(s);
      ao.strength = a.strength;
      const AssistResult r = assist(initial, labels, mesh.n_vertices(), ao);
      variants.emplace_back(s, r.uv);
      nlohmann::json j = io::to_json(r.metrics);
      j["adjust"] = region_json(r.adjust);
      j["fixed"] = region_json(r.fixed);
      j["max_fixed_uv_change"] = r.fixed.max_uv_change;
      j["time_ms"] = r.time_ms;
      per_map[s] = j;
      if (n == n_pics) pic_assisted[s] = r;
    }
    if (n == n_pics) {
      pic_initial = initial;
      maps = per_map;
      io::write_obj(a.out + "/initial.obj", initial.mesh, &initial.uv);
      for (size_t v = 1; v < variants.size(); ++v)
        io::write_obj(a.out + "/assisted_" + variants[v].first + ".obj", initial.mesh, &variants[v].second);
    }
    for (const auto& [label, uv] : variants) {
      const RemeshResult rm = remesh_geometry_image(initial.mesh, uv, n);
      const MeshReport rep = validate(rm.stitched);
      const HausdorffResult h = hausdorff(mesh, rm.stitched);
      nlohmann::json j{{"map", label}, {"n", n}, {"raw_faces", rm.raw.n_faces()}, {"vertices", rm.stitched.n_vertices()},
                       {"faces", rm.stitched.n_faces()}, {"manifold", rep.manifold},
                       {"genus", rep.genus ? nlohmann::json(*rep.genus) : nlohmann::json(nullptr)},
                       {"boundary_loops", rep.boundary_loops ? nlohmann::json(*rep.boundary_loops) : nlohmann::json(nullptr)},
                       {"hausdorff", hausdorff_json(h)}};
      if (!adjust_faces.empty()) {
        HausdorffOptions ho;
        ho.faces_a = adjust_faces;
        const HausdorffResult hr = hausdorff(mesh, rm.stitched, ho);
        j["hausdorff_adjust"] = {{"max", hr.a_to_b.max}, {"mean", hr.a_to_b.mean}, {"rms", hr.a_to_b.rms}};
      }
      remeshes.push_back(j);
      io::write_obj(a.out + "/remesh_" + label + "_" + std::to_string(n) + ".obj", rm.stitched);
      if (n == n_pics && a.pictures && label == "initial") io::write_geometry_image(a.out + "/geometry_image_initial.png", rm.image);
      if (n == n_pics && a.pictures) {
        const io::Image wire = io::render_mesh(rm.stitched, {.wireframe = true}, 600, 600);
        io::write_png(a.out + "/remesh_" + label + "_" + std::to_string(n) + ".png", wire);
      }
    }
    say("grid " + std::to_string(n) + ": maps and remeshes done");
  }
  report["maps"] = maps;
  report["remeshes"] = remeshes;

  // Pictures (the largest grid's maps).
  std::vector<std::pair<std::string, std::string>> pictures;  // caption, file
  if (a.pictures) {
    const Eigen::MatrixX3i rc = io::region_colors([&] {
      std::vector<Region> l(pic_initial.mesh.n_faces());
      for (int f = 0; f < pic_initial.mesh.n_faces(); ++f) l[f] = base_labels[pic_initial.face_parent[f]];
      return l;
    }());
    auto layout = [&](const UvMap& uv, const std::string& tag) {
      io::write_png(a.out + "/uv_regions_" + tag + ".png", io::render_uv_layout(uv, rc, 600));
      io::write_png(a.out + "/uv_stretch_" + tag + ".png", io::render_uv_layout(uv, io::stretch_colors(pic_initial.mesh, uv), 600));
      pictures.push_back({"UV layout by region (" + tag + ")", "uv_regions_" + tag + ".png"});
      pictures.push_back({"UV layout by stretch (" + tag + ")", "uv_stretch_" + tag + ".png"});
    };
    layout(pic_initial.uv, "initial");
    const io::Image ci = io::render_mesh(pic_initial.mesh, {.checker_uv = &pic_initial.uv, .checks = 24}, 600, 600);
    io::write_png(a.out + "/checker_initial.png", ci);
    pictures.push_back({"checkerboard through the initial map", "checker_initial.png"});
    for (const auto& [s, r] : pic_assisted) {
      layout(r.uv, s);
      const io::Image ca = io::render_mesh(pic_initial.mesh, {.checker_uv = &r.uv, .checks = 24}, 600, 600);
      io::write_png(a.out + "/checker_" + s + ".png", io::side_by_side(ci, ca));
      pictures.push_back({"checkerboard: initial (left) and assisted by " + s + " (right)", "checker_" + s + ".png"});
    }
    io::write_png(a.out + "/regions_3d.png", io::render_mesh(pic_initial.mesh, {.face_rgb = &rc}, 600, 600));
    pictures.push_back({"painted regions (R_a green, R_f yellow)", "regions_3d.png"});
    for (const auto& j : remeshes)
      if (j["n"] == n_pics) {
        const std::string f = "remesh_" + j["map"].get<std::string>() + "_" + std::to_string(n_pics) + ".png";
        pictures.push_back({"remesh " + std::to_string(n_pics) + "x" + std::to_string(n_pics) + " of the " + j["map"].get<std::string>() + " map", f});
      }
  }
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  report["time_s"] = total_s;
  io::write_file_atomic(a.out + "/report.json", report.dump(2) + "\n");

  // report.html: tables in the layout of the thesis's Tables 4.2, 4.3 and 4.5/4.6.
  const nlohmann::json& th = report["thesis"];
  std::ostringstream h;
  h << "<!doctype html><html><head><meta charset='utf-8'><title>uvbrush report: " << name
    << "</title><style>body{font-family:sans-serif;margin:24px}table{border-collapse:collapse;margin:8px 0 20px}"
       "td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}.t{color:#777}"
       "figure{display:inline-block;margin:6px}figcaption{font-size:13px;text-align:center}</style></head><body>";
  h << "<h1>uvbrush report: " << name << "</h1><p>" << mesh.n_vertices() << " vertices, " << mesh.n_faces() << " faces; R_a "
    << adjust_faces.size() << " faces, R_f " << sets.fixed.size() << " faces; total " << fmt(total_s, 3) << " s."
    << (is_disk ? "" : " Cut: " + fmt(cut.cut_percent) + "% of the edge length, " + std::to_string(cut.augment_iterations) + " augmentation steps.")
    << " Thesis values in grey where the thesis has the model.</p>";
  h << "<h2>Initial map (Table 4.2)</h2><table><tr><th>map</th><th>L2</th><th>L&infin;</th><th>edge err</th><th>angle err</th><th>area err</th><th>flips</th></tr>";
  for (auto it = maps.begin(); it != maps.end(); ++it) {
    const auto& m = it.value();
    h << "<tr><td>" << it.key() << "</td><td>" << fmt(m["L2_stretch"]) << "</td><td>" << fmt(m["Linf_stretch"]) << "</td><td>"
      << fmt(m["edge_distortion"]) << "</td><td>" << fmt(m["angle_distortion"]) << "</td><td>" << fmt(m["area_distortion"])
      << "</td><td>" << m["flipped"] << "</td></tr>";
  }
  if (th.is_object() && th.contains("edge"))
    h << "<tr class=t><td>thesis initial</td><td>" << th["L2_init"] << "</td><td></td><td>" << th["edge"] << "</td><td>" << th["angle"]
      << "</td><td>" << th["area"] << "</td><td></td></tr>";
  h << "</table>";
  h << "<h2>Initial vs assisted (Table 4.3), remesh " << n_pics << "&times;" << n_pics
    << "</h2><table><tr><th>map</th><th>L2</th><th>R_a density</th><th>H max</th><th>H mean</th><th>H mean on R_a</th><th>remesh F</th><th>closed manifold, genus</th></tr>";
  for (const auto& j : remeshes) {
    if (j["n"] != n_pics) continue;
    const std::string m = j["map"];
    h << "<tr><td>" << m << "</td><td>" << fmt(maps[m]["L2_stretch"]) << "</td><td>"
      << (maps[m].contains("adjust") ? fmt(maps[m]["adjust"]["density_after"]) : std::string("")) << "</td><td>"
      << fmt(j["hausdorff"]["max"]) << "</td><td>" << fmt(j["hausdorff"]["mean"]) << "</td><td>"
      << (j.contains("hausdorff_adjust") ? fmt(j["hausdorff_adjust"]["mean"]) : std::string("")) << "</td><td>" << j["faces"]
      << "</td><td>" << (j["manifold"].get<bool>() && j["boundary_loops"] == 0 ? "yes" : "no") << ", " << j["genus"] << "</td></tr>";
  }
  if (th.is_object())
    h << "<tr class=t><td>thesis init / user</td><td>" << th["L2_init"] << " / " << th["L2_user"] << "</td><td></td><td>"
      << th["hausdorff"]["64"][0] << " / " << th["hausdorff"]["64"][2] << "</td><td>" << th["hausdorff"]["64"][1] << " / "
      << th["hausdorff"]["64"][3] << "</td><td></td><td></td><td></td></tr>";
  h << "</table><h2>Hausdorff distance vs resolution (Tables 4.5 / 4.6)</h2><table><tr><th>n</th><th>faces</th>";
  std::vector<std::string> labels{"initial"};
  for (const auto& s : solvers) labels.push_back(s);
  for (const auto& l : labels) h << "<th>" << l << " max</th><th>" << l << " mean</th><th>" << l << " mean R_a</th>";
  if (th.is_object()) h << "<th class=t>thesis max init/user</th><th class=t>thesis mean init/user</th>";
  h << "</tr>";
  for (int n : a.grids) {
    h << "<tr><td>" << n << "</td><td>" << 2 * (n - 1) * (n - 1) << "</td>";
    for (const auto& l : labels)
      for (const auto& j : remeshes)
        if (j["n"] == n && j["map"] == l)
          h << "<td>" << fmt(j["hausdorff"]["max"]) << "</td><td>" << fmt(j["hausdorff"]["mean"]) << "</td><td>"
            << (j.contains("hausdorff_adjust") ? fmt(j["hausdorff_adjust"]["mean"]) : std::string("")) << "</td>";
    const std::string key = std::to_string(n);
    if (th.is_object() && th["hausdorff"].contains(key))
      h << "<td class=t>" << th["hausdorff"][key][0] << " / " << th["hausdorff"][key][2] << "</td><td class=t>"
        << th["hausdorff"][key][1] << " / " << th["hausdorff"][key][3] << "</td>";
    h << "</tr>";
  }
  h << "</table><p>Distances in model units; the bounding-box diagonal is " << fmt(report["input"]["bbox_diagonal"].get<double>())
    << ". &ldquo;mean&rdquo; is the larger one-sided area-weighted mean; &ldquo;mean R_a&rdquo; samples only the original's R_a faces.</p>";
  h << "<h2>Pictures</h2>";
  for (const auto& [caption, file] : pictures) {
    std::ifstream f(a.out + "/" + file, std::ios::binary);
    std::ostringstream ss;
    ss << f.rdbuf();
    h << "<figure><img src='data:image/png;base64," << base64(ss.str()) << "' width=400><figcaption>" << caption << "</figcaption></figure>";
  }
  h << "</body></html>\n";
  io::write_file_atomic(a.out + "/report.html", h.str());

  // Summary on stdout.
  if (a.json) {
    print_json(report);
  } else {
    std::cout << "\n" << name << ": " << mesh.n_faces() << " faces, R_a " << adjust_faces.size() << " faces\n";
    std::cout << std::left << std::setw(10) << "map" << std::right << std::setw(6) << "n" << std::setw(9) << "L2" << std::setw(10)
              << "R_a dens" << std::setw(11) << "H max" << std::setw(11) << "H mean" << std::setw(12) << "H mean R_a" << "\n";
    for (const auto& j : remeshes) {
      const std::string m = j["map"];
      std::cout << std::left << std::setw(10) << m << std::right << std::setw(6) << j["n"].get<int>() << std::setw(9)
                << fmt(maps[m]["L2_stretch"]) << std::setw(10)
                << (maps[m].contains("adjust") ? fmt(maps[m]["adjust"]["density_after"]) : std::string("-")) << std::setw(11)
                << fmt(j["hausdorff"]["max"]) << std::setw(11) << fmt(j["hausdorff"]["mean"]) << std::setw(12)
                << (j.contains("hausdorff_adjust") ? fmt(j["hausdorff_adjust"]["mean"]) : std::string("-")) << "\n";
    }
    std::cout << "(L2 and density of the map built for the largest grid) report: " << a.out << "/report.html, "
              << fmt(total_s, 3) << " s\n";
  }
  return kOk;
}

void add_common(CLI::App* cmd, RunArgs& a) {
  cmd->add_option("--out", a.out, "output folder (created)");
  cmd->add_option("--solver", a.solver, "only this assist solver (default: both)")->check(CLI::IsMember({"descent", "spring"}));
  cmd->add_option("--grids", a.grids, "geometry-image sizes n")->delimiter(',')->check(CLI::Range(2, 4097));
  cmd->add_option("--strength", a.strength, "multiplies the R_a weight")->check(CLI::Range(1e-6, 1e6));
  cmd->add_flag("!--no-pictures", a.pictures, "skip the PNG pictures");
  cmd->add_flag("--json", a.json, "print report.json on stdout");
}

}  // namespace

void add_run(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("run", "Cut, initial and assisted maps, remeshes, distances, pictures and a report");
  auto a = std::make_shared<RunArgs>();
  cmd->add_option("MESH", a->path, "input mesh")->required();
  a->regions.add_to(cmd);
  add_common(cmd, *a);
  cmd->callback([&action, a] {
    action = [a] { return run_pipeline(*a, nullptr, std::filesystem::path(a->path).stem().string()); };
  });
}

void add_demo(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("demo", "`run` on the generated cube (the seed thesis's Cube) with its 12 sharp edges painted");
  auto a = std::make_shared<RunArgs>();
  a->out = "uvbrush-demo";
  add_common(cmd, *a);
  cmd->callback([&action, a] {
    action = [a] {
      const TriMesh cube = generate_cube(30);
      RunArgs r = *a;
      r.regions.adjust_sharp = 30;
      return run_pipeline(r, &cube, "cube");
    };
  });
}

}  // namespace uvbrush::cli
