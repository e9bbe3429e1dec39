#include <unistd.h>

#include <chrono>

#include "common.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline.h"

namespace uvbrush::cli {

nlohmann::json param_json(const ParamOptions& o, const ParamResult& r, double total_ms) {
  nlohmann::json j = io::to_json(r.metrics);
  j["method"] = to_string(o.method);
  j["domain"] = to_string(o.domain);
  j["iterations"] = r.iterations;
  j["l2_history"] = r.l2_history;
  j["chords_on_a_side"] = r.chords_on_a_side;
  j["time_ms"] = total_ms;
  j["stage_ms"] = r.time_ms;
  j["uv_count"] = r.uv.uv.rows();
  j["was_cut"] = r.was_cut;
  if (r.was_cut) {
    j["cut_edges"] = r.cut.cut_edges;
    j["cut_percent"] = r.cut.cut_percent;
    j["cut_nodes"] = r.cut.cut_nodes;
    j["cut_paths"] = r.cut.cut_paths;
    j["augment_iterations"] = r.cut.augment_iterations;
    j["augment_l2"] = r.cut.augment_l2;
    j["grid_intervals"] = r.grid_intervals;
    j["inserted_vertices"] = r.inserted_vertices;
  }
  return j;
}

void add_param(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("param", "Parameterize a mesh onto the unit square or circle");
  struct Args {
    std::string path, out, domain = "square", method = "yoshizawa", backend = "auto", start = "meanvalue";
    bool json = false;
    int max_iterations = 30, corner_candidates = 1;
    double eta = 0.5;
    bool no_damping = false;
    double damping_min_gain = 0.01;
    int max_augment = 50, augment_rounds = CutOptions{}.augment_iterations, grid = 257;
    bool augment = false, no_augment = false, no_insert = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("MESH", a->path, "input mesh")->required();
  cmd->add_option("-o,--output", a->out, "output OBJ with per-corner UVs")->required();
  cmd->add_option("--domain", a->domain, "square or circle")->check(CLI::IsMember({"square", "circle"}));
  cmd->add_option("--method", a->method, "yoshizawa, floater, meanvalue or tutte")
      ->check(CLI::IsMember({"yoshizawa", "floater", "meanvalue", "tutte"}));
  cmd->add_option("--max-iterations", a->max_iterations, "Yoshizawa reweighting rounds")->check(CLI::Range(0, 10000));
  cmd->add_option("--eta", a->eta, "Yoshizawa exponent in (0, 1]")->check(CLI::Range(1e-6, 1.0));
  cmd->add_flag("--no-damping", a->no_damping, "stop at the first stretch rise instead of halving eta");
  cmd->add_option("--damping-min-gain", a->damping_min_gain,
                  "retry a stretch rise damped only while the last accepted round gained at least this fraction (0 = always)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--corner-candidates", a->corner_candidates, "square corner phases to try")->check(CLI::Range(1, 64));
  cmd->add_option("--solver", a->backend, "LU: auto (dense below 48 unknowns, KLU below 2000, else multifrontal), multifrontal, umfpack, klu, eigen or dense")
      ->check(CLI::IsMember({"auto", "multifrontal", "umfpack", "klu", "eigen", "dense"}));
  cmd->add_option("--start", a->start, "Yoshizawa's starting weights: floater, meanvalue or tutte")
      ->check(CLI::IsMember({"floater", "meanvalue", "tutte"}));
  cmd->add_option("--grid", a->grid, "geometry-image size n the boundary is quantised for (G = n - 1)")
      ->check(CLI::Range(2, 4194305));
  cmd->add_option("--max-augment", a->max_augment, "cut augmentation steps at most")->check(CLI::Range(0, 10000));
  cmd->add_option("--augment-rounds", a->augment_rounds, "Yoshizawa rounds of each circle map inside the augmentation")->check(CLI::Range(0, 100));
  cmd->add_flag("--augment", a->augment, "force cut augmentation (also on single-loop disks)");
  cmd->add_flag("--no-augment", a->no_augment, "no cut augmentation");
  cmd->add_flag("--no-insert", a->no_insert, "fail instead of splitting chords the square cannot avoid");
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->callback([&action, a] {
    action = [a] {
      const auto t0 = std::chrono::steady_clock::now();
      io::require_output_folder(a->out);
      const Input input = load_input(a->path);
      const RepairResult& prepared = input.prepared;
      ParamOptions o;
      o.domain = parse_domain(a->domain);
      o.method = parse_method(a->method);
      o.stretch.max_iterations = a->max_iterations;
      o.stretch.eta = a->eta;
      o.stretch.start = parse_weight_kind(a->start);
      o.stretch.damping = !a->no_damping;
      o.stretch.damping_min_gain = a->damping_min_gain;
      o.stretch.backend = parse_lu_backend(a->backend);
      o.corner_candidates = a->corner_candidates;
      o.cut.max_augment = a->max_augment;
      o.cut.augment_iterations = a->augment_rounds;
      o.grid = a->grid;
      o.allow_insertion = !a->no_insert;
      o.cut.augment = a->augment ? 1 : a->no_augment ? 0 : -1;
      if (!a->json) o.on_progress = progress_line;
      o.stretch.on_round = [](int round, double l2, bool accepted) {
        static const bool tty = ::isatty(2);
        if (tty) std::cerr << "\ryoshizawa round " << round << "  L2 " << l2 << (accepted ? "" : " (rejected)") << "      " << std::flush;
      };
      const ParamResult r = parameterize(prepared.mesh, o);
      io::write_obj(a->out, r.mesh, &r.uv);
      const double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      const nlohmann::json j = param_json(o, r, total);
      if (a->json) {
        print_json(j);
      } else {
        std::cout << "wrote " << a->out << "\n  L2 stretch " << r.metrics.l2_stretch << "  Linf " << r.metrics.linf_stretch
                  << "  flipped " << r.metrics.flipped << "  iterations " << r.iterations << "  time " << total << " ms\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
