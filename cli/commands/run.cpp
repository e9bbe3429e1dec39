// `uvbrush run` and `uvbrush demo`: flags -> PipelineOptions, one run_pipeline() on the mesh's
// Project (one initial map, one assisted map per solver, remeshes at every size), then the files:
// maps, remeshes, pictures, report.json, report.html and a summary table.
#include <unistd.h>

#include <chrono>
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
#include "uvbrush/io/report_html.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::cli {
namespace {

std::string fmt(double x, int prec = 4) {
  std::ostringstream s;
  s << std::setprecision(prec) << x;
  return s.str();
}

struct RunArgs {
  std::string path, out = "uvbrush-run", solver;  // solver empty = both
  RegionArgs regions;
  ParamFlags map;
  AssistFlags assist;
  PipelineOptions pipeline;
  bool json = false, no_pictures = false;
};

int run_command(const RunArgs& a, const TriMesh* generated, const std::string& name) {
  namespace fs = std::filesystem;
  const auto t_start = std::chrono::steady_clock::now();
  PipelineOptions o = a.pipeline;
  o.map = a.map.resolve();
  o.assist = a.assist.resolve();
  if (!a.solver.empty()) {
    if (a.solver != "descent" && a.solver != "spring") throw InvalidOption("--solver: '" + a.solver + "' is not descent or spring");
    o.solvers = {parse_assist_solver(a.solver)};
  }
  check_options(o);
  const bool tty = ::isatty(2);
  auto say = [&](const std::string& s) {
    if (!a.json || tty)
      std::cerr << "[" << std::fixed << std::setprecision(1)
                << std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count() << " s] " << s << "\n"
                << std::defaultfloat;
  };
  io::LoadedMesh generated_mesh;
  if (generated) generated_mesh.mesh = *generated, generated_mesh.format = "generated";
  const Input input = generated ? prepare_input(std::move(generated_mesh)) : load_input(a.path);
  {  // made only once the input is known to be good
    std::error_code ec;
    if (fs::exists(a.out, ec) && !fs::is_directory(a.out, ec)) throw IoError(a.out + ": --out exists and is not a folder");
    fs::create_directories(a.out, ec);
    if (ec) throw IoError(a.out + ": cannot create the output folder (" + ec.message() + ")");
  }
  Project& project = *input.project;
  const TriMesh& mesh = project.mesh();
  const RegionSets sets = a.regions.resolve(project);
  o.on_progress = [&](const std::string& stage, double) { say(stage + " done"); };
  say("mesh " + name + ": " + std::to_string(mesh.n_vertices()) + " V, " + std::to_string(mesh.n_faces()) + " F");
  const PipelineResult r = run_pipeline(project, sets, o);
  std::error_code ec_ignored;
  if (r.n_both > 0) std::cerr << "uvbrush: " << r.n_both << " face(s) are in both regions; they are fixed\n";
  const ParamResult& initial = *r.initial;

  nlohmann::json report;
  report["input"] = io::to_json(mesh, project.prepared().report);
  report["input"]["name"] = name;
  report["regions"] = {{"adjust", r.regions.adjust.size()}, {"fixed", r.regions.fixed.size()}};
  if (initial.was_cut)
    report["cut"] = {{"cut_edges", initial.cut.cut_edges}, {"cut_percent", initial.cut.cut_percent},
                     {"cut_nodes", initial.cut.cut_nodes}, {"augment_iterations", initial.cut.augment_iterations},
                     {"augment_l2", initial.cut.augment_l2}};
  report["thesis"] = io::thesis_reference(name);
  report["initial_maps"] = r.initial_maps;
  report["grids"] = o.grids;
  report["options"] = io::to_json(o);
  nlohmann::json maps;
  maps["initial"] = io::to_json(initial.metrics);
  maps["initial"]["grid_intervals"] = initial.grid_intervals;
  for (const auto& [slot, ar] : r.assisted) {
    // assist's own report (metrics, regions, density_ratio, adjust_ratio with its groups, warnings,
    // and the options it ran with: a selection's adjust_ratio included), as `uvbrush assist --json`.
    nlohmann::json j = io::to_json(*ar, initial, ar->options);
    j.erase("initial");  // maps["initial"] has it
    j["time_ms"] = ar->time_ms;
    maps[to_string(slot)] = j;
  }
  report["maps"] = maps;
  nlohmann::json remeshes = nlohmann::json::array();
  const int n_pics = *std::max_element(o.grids.begin(), o.grids.end());
  // A run cut short leaves no report of an earlier run beside its own files: the old reports go
  // first, and report.json, written last, says the folder's files are one complete run.
  for (const char* old : {"/report.json", "/report.html"}) fs::remove(a.out + old, ec_ignored);
  io::write_obj(a.out + "/initial.obj", initial.mesh, &initial.uv);
  for (const auto& [slot, ar] : r.assisted)
    io::write_obj(a.out + "/assisted_" + std::string(to_string(slot)) + ".obj", initial.mesh, &ar->uv);
  for (const auto& rm : r.remeshes) {
    for (const std::string& w : rm->warnings) std::cerr << "uvbrush: warning: " << w << "\n";
    remeshes.push_back(io::to_json(*rm));
    const std::string label = to_string(rm->slot), tag = label + "_" + std::to_string(rm->n);
    io::write_obj(a.out + "/remesh_" + tag + ".obj", rm->remesh.stitched, &rm->remesh.stitched_uv);
    if (rm->n == n_pics && !a.no_pictures) {
      if (rm->slot == MapSlot::Initial) io::write_geometry_image(a.out + "/geometry_image_initial.png", rm->remesh.image);
      io::write_png(a.out + "/remesh_" + tag + ".png", io::render_mesh(rm->remesh.stitched, {.wireframe = true}, 600, 600));
    }
  }
  report["remeshes"] = remeshes;

  // Pictures of the maps (the remesh pictures above are of the largest grid).
  std::vector<std::pair<std::string, std::string>> pictures;  // caption, file
  if (!a.no_pictures) {
    const Eigen::MatrixX3i rc = io::region_colors(project.map_labels(sets));
    auto add = [&](const std::string& caption, const std::string& file, const io::Image& im) {
      io::write_png(a.out + "/" + file, im);
      pictures.push_back({caption, a.out + "/" + file});
    };
    auto layout = [&](const UvMap& uv, const std::string& tag) {
      add("UV layout by region (" + tag + ")", "uv_regions_" + tag + ".png", io::render_uv_layout(uv, rc, 600));
      add("UV layout by stretch (" + tag + ")", "uv_stretch_" + tag + ".png",
          io::render_uv_layout(uv, io::stretch_colors(initial.mesh, uv), 600));
    };
    layout(initial.uv, "initial");
    const io::Image ci = io::render_mesh(initial.mesh, {.checker_uv = &initial.uv, .checks = 24}, 600, 600);
    add("checkerboard through the initial map", "checker_initial.png", ci);
    for (const auto& [slot, ar] : r.assisted) {
      const std::string s = to_string(slot);
      layout(ar->uv, s);
      const io::Image ca = io::render_mesh(initial.mesh, {.checker_uv = &ar->uv, .checks = 24}, 600, 600);
      add("checkerboard: initial (left) and assisted by " + s + " (right)", "checker_" + s + ".png", io::side_by_side(ci, ca));
    }
    add("painted regions (R_a green, R_f yellow)", "regions_3d.png", io::render_mesh(initial.mesh, {.face_rgb = &rc}, 600, 600));
    for (const auto& rm : r.remeshes)
      if (rm->n == n_pics) {
        const std::string label = to_string(rm->slot);
        pictures.push_back({"remesh " + std::to_string(n_pics) + "x" + std::to_string(n_pics) + " of the " + label + " map",
                            a.out + "/remesh_" + label + "_" + std::to_string(n_pics) + ".png"});
      }
  }
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  report["time_s"] = total_s;
  io::write_file_atomic(a.out + "/report.html", io::report_html(report, pictures));
  io::write_file_atomic(a.out + "/report.json", report.dump(2) + "\n");  // last: the run is complete

  if (a.json) {
    print_json(report);
  } else {
    std::cout << "\n" << name << ": " << mesh.n_faces() << " faces, R_a " << r.regions.adjust.size() << " faces, "
              << r.initial_maps << " initial map (grid quantum " << initial.grid_intervals << ")\n";
    std::cout << std::left << std::setw(10) << "map" << std::right << std::setw(6) << "n" << std::setw(9) << "L2" << std::setw(10)
              << "R_a dens" << std::setw(11) << "H max" << std::setw(11) << "H mean" << std::setw(12) << "H mean R_a"
              << std::setw(11) << "UV shift" << "\n";
    for (const auto& j : remeshes) {
      const std::string m = j["map"];
      auto h = [&](const char* which, const char* key) {
        return j.contains(which) ? fmt(j[which][key].get<double>()) : std::string("-");
      };
      std::cout << std::left << std::setw(10) << m << std::right << std::setw(6) << j["n"].get<int>() << std::setw(9)
                << fmt(maps[m]["L2_stretch"].get<double>()) << std::setw(10)
                << (maps[m].contains("adjust") ? fmt(maps[m]["adjust"]["density_after"].get<double>()) : std::string("-"))
                << std::setw(11) << h("hausdorff", "max") << std::setw(11) << h("hausdorff", "mean") << std::setw(12)
                << h("hausdorff_adjust", "mean") << std::setw(11) << fmt(j["max_uv_displacement"].get<double>(), 3) << "\n";
    }
    std::cout << "report: " << a.out << "/report.html, " << fmt(total_s, 3) << " s\n";
  }
  return kOk;
}

void add_common(CLI::App* cmd, RunArgs& a) {
  cmd->add_option("--out", a.out, "output folder (created)");
  cmd->add_option("--solver", a.solver, "only this assist solver (default: both)");
  cmd->add_option("--grids", a.pipeline.grids, "geometry-image sizes n (every size is served by one initial map)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--strength", a.assist.options.strength, "multiplies the R_a weight")->capture_default_str();
  cmd->add_option("--adjust-ratio", a.assist.options.adjust_ratio,
                  "target: R_a's texel density R times the rest's (the strength is searched; 0 = off)")->capture_default_str();
  cmd->add_option("--grid", a.map.options.grid, "geometry-image size n the initial map's boundary is quantised for")
      ->capture_default_str();
  cmd->add_flag("--no-pictures", a.no_pictures, "skip the PNG pictures");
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
    action = [a] { return run_command(*a, nullptr, std::filesystem::path(a->path).stem().string()); };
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
      return run_command(r, &cube, "cube");
    };
  });
}

}  // namespace uvbrush::cli
