// `uvbrush assist`: regions from the flags, the initial map (Project::map() with param's flags, or
// --init read back), one Project::assist(), the OBJ and the report.
#include <unistd.h>

#include <chrono>

#include "common.h"
#include "region_args.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::cli {

void add_assist_flags(CLI::App* cmd, AssistFlags& f) {
  AssistOptions& o = f.options;
  cmd->add_option("--solver", f.solver, "descent or spring (fast); both keep R_f bit-identical");
  cmd->add_option("--strength", o.strength, "multiplies the R_a weight of the thesis's eq. 3.4")->capture_default_str();
  cmd->add_option("--spring-eta", o.spring.eta, "spring exponent: D_ij /= Lw(v_j)^eta")->capture_default_str();
  cmd->add_option("--direction", f.direction, "descent line-search direction: gradient (default) or random (the thesis's)");
  cmd->add_option("--sweeps", o.descent.max_sweeps, "descent passes at most")->capture_default_str();
  cmd->add_option("--global-steps", o.descent.global_steps,
                  "descent: projected Newton steps on the whole map before the sweeps (0 = sweeps only)")->capture_default_str();
  cmd->add_option("--seed", o.descent.seed, "random seed of the descent directions")->capture_default_str();
  cmd->add_option("--adjust-ratio", o.adjust_ratio,
                  "target: R_a's texel density R times the rest's (the strength is searched; 0 = off)")->capture_default_str();
}

AssistOptions AssistFlags::resolve() const {
  AssistOptions o = options;
  if (!solver.empty()) {
    if (solver != "descent" && solver != "spring") throw InvalidOption("--solver: '" + solver + "' is not descent or spring");
    o.solver = parse_assist_solver(solver);
  }
  if (!direction.empty()) {
    if (direction != "gradient" && direction != "random")
      throw InvalidOption("--direction: '" + direction + "' is not gradient or random");
    o.descent.gradient_direction = direction == "gradient";
  }
  check_options(o);
  return o;
}

void add_assist(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("assist", "Re-parameterize so painted regions get more resolution (R_a) or stay as they are (R_f)");
  struct Args {
    std::string path, out, init;
    RegionArgs regions;
    AssistFlags flags;
    bool json = false, force = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("MESH", a->path, "input mesh")->required();
  cmd->add_option("-o,--output", a->out, "output mesh with per-corner UVs: .obj, .glb, .gltf or .ply (by extension)")->required();
  a->regions.add_to(cmd);
  cmd->add_option("--init", a->init, "start from this map (an OBJ of uvbrush param on the same mesh)");
  add_assist_flags(cmd, a->flags);
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->add_flag("--force", a->force, "overwrite an output that is one of the inputs");
  cmd->callback([&action, a] {
    action = [a] {
      const auto t0 = std::chrono::steady_clock::now();
      AssistOptions o = a->flags.resolve();
      require_one_stdout_use(a->out, a->json);
      io::require_output_folder(a->out);
      io::check_writable_mesh_path(a->out);
      require_not_an_input(a->out, {a->path, a->init, a->regions.selection, a->regions.labels, a->regions.seams}, a->force);
      const Input input = load_input(a->path);
      Project& project = *input.project;
      if (project.parts() > 1)  // the reason the regions cannot be used, before whether they are empty
        throw InvalidInput("assist: the mesh has " + std::to_string(project.parts()) +
                           " parts; assist works on a one-part mesh so far (split the parts, e.g. one file per part)");
      const RegionSets sets = a->regions.resolve(project);
      if (sets.adjust.empty() && sets.fixed.empty())
        throw InvalidInput(a->regions.given() ? "selection is empty: the regions given match no face"
                                              : "selection is empty: give --selection, --labels or a selector (--adjust-sharp, --adjust-sphere, --fixed-sphere)");

      // The initial map: the given one, or exactly what `uvbrush param` computes.
      if (!a->init.empty()) {
        const io::LoadedMesh init = read_mesh(a->init);
        require_uv(init, a->init);
        project.adopt_map(init.mesh, *init.uv);
      } else {
        project.map(project.seam_options({}, sets));  // what `uvbrush param` (with --seams) computes
      }
      static const bool tty = ::isatty(2) && !globals().quiet && globals().progress == "text";
      if (!a->json && tty)
        o.descent.on_sweep = [](int pass, double E) { std::cerr << "\rdescent step " << pass << "  Ew " << E << "      " << std::flush; };
      const auto r = project.assist(sets, o);
      if (!a->json && tty) std::cerr << "\n";
      for (const std::string& w : project.warnings()) std::cerr << "uvbrush: warning: " << w << "\n";
      for (const std::string& w : r->warnings) std::cerr << "uvbrush: warning: " << w << "\n";
      const auto initial = project.initial();
      const io::MeshAttributes attributes = map_attributes(input, *initial, a->path, a->out);
      write_output_mesh(a->out, initial->mesh, &r->uv, &attributes);
      const double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      nlohmann::json j = io::to_json(*r, *initial, o);
      j["time_ms"] = total;
      std::vector<std::string> all = project.warnings();  // the initial map's (cut, recovered weights), then the assist's
      all.insert(all.end(), r->warnings.begin(), r->warnings.end());
      j["warnings"] = all;
      j["repairs"] = io::repairs_json(input.prepared());
      j["vertex_list"] = io::vertex_list_json(project.input().n_vertices(), input.prepared(), *initial);
      if (a->json) {
        print_json(j);
      } else if (!globals().quiet) {
        summary_stream(a->out) << "wrote " << a->out << "\n  L2 stretch " << initial->metrics.l2_stretch << " -> " << r->metrics.l2_stretch
                  << ", flipped " << r->metrics.flipped << "\n  R_a: " << r->adjust.faces << " faces, density "
                  << r->adjust.density_before << " -> " << r->adjust.density_after
                  << (r->ratio.whole > 0 ? " (x" + short_double(r->ratio.whole) + " the rest's"
                      : r->adjust.faces == 0 ? std::string(" (no R_a face") : std::string(" (no other face"))
                  << (r->ratio.requested <= 0 ? std::string()
                      : r->ratio.groups.empty()
                          ? ", asked " + io::format_double(r->ratio.requested)
                          : "; in no group x" + io::format_double(r->ratio.achieved) + ", asked " + io::format_double(r->ratio.requested))
                  << ")\n  R_f: " << r->fixed.faces
                  << " faces, max UV change " << r->fixed.max_uv_change << "\n";
        for (const GroupRatioReport& g : r->ratio.groups)
          std::cout << "  group " << g.name << ": " << g.faces << " faces, x" << g.achieved << " the rest's"
                    << (g.requested > 0 ? ", asked " + io::format_double(g.requested) + (g.met ? " (met)" : " (not met)") : std::string())
                    << ", strength " << g.strength << "\n";
        std::cout << "  " << total << " ms\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
