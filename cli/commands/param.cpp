// `uvbrush param`: flags bound to ParamOptions (its defaults and check_options() ranges), one
// Project::map(), the OBJ and the report.
#include <unistd.h>

#include <chrono>

#include "common.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::cli {

void add_param_flags(CLI::App* cmd, ParamFlags& f) {
  ParamOptions& o = f.options;
  cmd->add_option("--domain", f.domain, "square or circle")->default_str(to_string(o.domain));
  cmd->add_option("--method", f.method, "yoshizawa, floater, meanvalue or tutte")->default_str(to_string(o.method));
  cmd->add_option("--max-iterations", o.stretch.max_iterations, "Yoshizawa reweighting rounds")->capture_default_str();
  cmd->add_option("--eta", o.stretch.eta, "Yoshizawa exponent in (0, 1]")->capture_default_str();
  cmd->add_option("--tolerance", o.stretch.relative_tolerance,
                  "stop Yoshizawa after a round that lowers L2 by less than this fraction (0 = run every round)")
      ->capture_default_str();
  cmd->add_option("--polish-steps", o.stretch.polish_steps,
                  "Yoshizawa: Newton steps on the L2 stretch after the reweighting (0 = the reweighting alone)")
      ->capture_default_str();
  cmd->add_flag("--no-damping", f.no_damping, "stop at the first stretch rise instead of halving eta");
  cmd->add_option("--damping-min-gain", o.stretch.damping_min_gain,
                  "retry a stretch rise damped only while the last accepted round gained at least this fraction (0 = always)")
      ->capture_default_str();
  cmd->add_option("--corner-candidates", o.corner_candidates, "square corner phases to try")->capture_default_str();
  cmd->add_option("--lu", f.lu, "LU backend: auto (dense below 48 unknowns, KLU below 2000, else multifrontal), multifrontal, umfpack, klu, eigen or dense")
      ->default_str(to_string(o.stretch.backend));
  cmd->add_option("--solver", f.deprecated_solver, "deprecated spelling of --lu");
  cmd->add_option("--start", f.start, "Yoshizawa's starting weights: floater, meanvalue or tutte")->default_str(to_string(o.stretch.start));
  cmd->add_option("--grid", o.grid, "geometry-image size n the boundary is quantised for (G = n - 1); any other size is re-quantised by remesh")
      ->capture_default_str();
  cmd->add_option("--max-augment", o.cut.max_augment, "cut augmentation steps at most")->capture_default_str();
  cmd->add_option("--augment-rounds", o.cut.circle_rounds, "Yoshizawa rounds of each circle map inside the augmentation")
      ->capture_default_str();
  cmd->add_option("--coarse-above", o.cut.coarse_above, "meshes with more faces plan the cut augmentation on a coarse copy (faster at 1M faces; -1 = off, 0 = always)")
      ->capture_default_str();
  cmd->add_option("--coarse-faces", o.cut.coarse_faces, "faces of that coarse copy")->capture_default_str();
  cmd->add_option("--initial-cut", f.initial_cut, "closed meshes with handles: auto (the one whose circle map stretches less), peel or loops (shortest system of loops)")
      ->default_str(to_string(o.cut.initial));
  cmd->add_option("--loop-bases", o.cut.loop_bases, "base points tried for the shortest loops")->capture_default_str();
  cmd->add_option("--homology-bases", o.cut.homology_bases, "base points whose loops compete for the shortest homology basis (0 = off)")->capture_default_str();
  cmd->add_option("--tighten-steps", o.cut.tighten_steps, "cut-paths replaced at most by the shortest path across their annulus (0 = off)")->capture_default_str();
  cmd->add_flag("--augment", f.augment, "force cut augmentation (also on single-loop disks)");
  cmd->add_flag("--no-augment", f.no_augment, "no cut augmentation");
  cmd->add_flag("--no-insert", f.no_insert, "fail instead of splitting chords the square cannot avoid");
  cmd->add_option("--texture-size", o.pack.texture_size, "several parts: texels per side of the texture the gutter is measured in")
      ->capture_default_str();
  cmd->add_option("--gutter", o.pack.gutter_texels, "several parts: texels between two charts of the atlas")->capture_default_str();
}

ParamOptions ParamFlags::resolve() const {
  try {
    return resolve_unchecked();
  } catch (const InvalidOption&) {
    throw;
  } catch (const InvalidInput& e) {
    throw InvalidOption(e.what());  // a bad name given to a flag is a usage error
  }
}

ParamOptions ParamFlags::resolve_unchecked() const {
  ParamOptions o = options;
  if (!domain.empty()) o.domain = parse_domain(domain);
  if (!method.empty()) o.method = parse_method(method);
  if (!start.empty()) o.stretch.start = parse_weight_kind(start);
  if (!initial_cut.empty()) o.cut.initial = parse_initial_cut(initial_cut);
  std::string backend = lu;
  if (!deprecated_solver.empty()) {
    std::cerr << "uvbrush: warning: param --solver is deprecated; use --lu " << deprecated_solver << "\n";
    if (!backend.empty() && backend != deprecated_solver)
      throw InvalidOption("--solver " + deprecated_solver + " and --lu " + backend + " disagree (--solver is the old name of --lu)");
    backend = deprecated_solver;
  }
  if (!backend.empty()) o.stretch.backend = parse_lu_backend(backend);
  if (no_damping) o.stretch.damping = false;
  if (no_insert) o.allow_insertion = false;
  if (augment) o.cut.augment = 1;
  if (no_augment) o.cut.augment = 0;
  check_options(o);
  return o;
}

void add_param(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("param", "Parameterize a mesh onto the unit square or circle");
  struct Args {
    std::string path, out, seams;
    ParamFlags flags;
    bool json = false, force = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("MESH", a->path, "input mesh")->required();
  cmd->add_option("-o,--output", a->out, "output mesh with per-corner UVs: .obj, .glb, .gltf or .ply (by extension)")->required();
  add_param_flags(cmd, a->flags);
  cmd->add_option("--seams", a->seams,
                  "seam JSON {\"seams\": [[v0, v1], ...], \"no_seam\": [face ids]}: edges (or shortest edge paths) the cut "
                  "must contain, faces it keeps off");
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->add_flag("--force", a->force, "overwrite an output that is one of the inputs");
  cmd->callback([&action, a] {
    action = [a] {
      const auto t0 = std::chrono::steady_clock::now();
      ParamOptions o = a->flags.resolve();
      require_one_stdout_use(a->out, a->json);
      io::require_output_folder(a->out);
      io::check_writable_mesh_path(a->out);
      require_not_an_input(a->out, {a->path, a->seams}, a->force);
      Input input = load_input(a->path);
      if (!a->seams.empty()) {
        RegionSets seams = io::read_selection(a->seams);
        seams.adjust.clear(), seams.fixed.clear();  // param paints nothing
        o = input.project->seam_options(o, seams);
      }
      if (!a->json || progress_with_json()) o.on_progress = progress_line;
      o.stretch.on_round = [](int round, double l2, bool accepted) {
        static const bool tty = ::isatty(2) && !globals().quiet && globals().progress == "text";
        if (tty) std::cerr << "\ryoshizawa round " << round << "  L2 " << l2 << (accepted ? "" : " (rejected)") << "      " << std::flush;
      };
      const auto r = input.project->map(o);
      const io::MeshAttributes attributes = map_attributes(input, *r, a->path, a->out);
      write_output_mesh(a->out, r->mesh, &r->uv, &attributes);
      const double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      nlohmann::json j = io::to_json(*r, o);
      j["time_ms"] = total;
      j["warnings"] = input.project->warnings();
      j["repairs"] = io::repairs_json(input.prepared());
      j["vertex_list"] = io::vertex_list_json(input.project->input().n_vertices(), input.prepared(), *r);
      verbose_stages(r->time_ms);
      for (const std::string& w : input.project->warnings()) std::cerr << "uvbrush: warning: " << w << "\n";
      if (a->json) {
        print_json(j);
      } else if (!globals().quiet) {
        summary_stream(a->out) << "wrote " << a->out << "\n  L2 stretch " << r->metrics.l2_stretch << "  Linf " << r->metrics.linf_stretch
                  << "  flipped " << r->metrics.flipped << "  iterations " << r->iterations << "  time " << total << " ms\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
