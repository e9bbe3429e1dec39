#include <unistd.h>

#include <chrono>
#include <sstream>

#include "common.h"
#include "region_args.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline.h"

namespace uvbrush::cli {

nlohmann::json region_json(const RegionReport& r) { return io::to_json(r); }

namespace {

// Labels for faces appended by chord splits (unknown parents in an init OBJ): the label of an
// earlier face sharing an edge with them.
void label_appended_faces(const TriMesh& m, int n_known, std::vector<Region>& labels) {
  for (int f = n_known; f < m.n_faces(); ++f) {
    labels[f] = Region::None;
    for (int g = 0; g < f && labels[f] == Region::None; ++g) {
      int shared = 0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) shared += m.F(f, a) == m.F(g, b);
      if (shared == 2) labels[f] = labels[g];
    }
  }
}

}  // namespace

void add_assist(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("assist", "Re-parameterize so painted regions get more resolution (R_a) or stay as they are (R_f)");
  struct Args {
    std::string path, out, init, solver = "descent", direction = "gradient";
    RegionArgs regions;
    double strength = 1, spring_eta = 0.5;
    int sweeps = 20;
    std::uint64_t seed = 1;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("MESH", a->path, "input mesh")->required();
  cmd->add_option("-o,--output", a->out, "output OBJ with per-corner UVs")->required();
  a->regions.add_to(cmd);
  cmd->add_option("--init", a->init, "start from this map (an OBJ of uvbrush param on the same mesh)");
  cmd->add_option("--solver", a->solver, "descent (keeps R_f) or spring (fast, ignores R_f)")
      ->check(CLI::IsMember({"descent", "spring"}));
  cmd->add_option("--strength", a->strength, "multiplies the R_a weight of the thesis's eq. 3.4")->check(CLI::Range(1e-6, 1e6));
  cmd->add_option("--spring-eta", a->spring_eta, "spring exponent: D_ij /= Lw(v_j)^eta")->check(CLI::Range(1e-3, 1.0));
  cmd->add_option("--direction", a->direction, "descent line-search direction: gradient (default) or random (the thesis's)")
      ->check(CLI::IsMember({"gradient", "random"}));
  cmd->add_option("--sweeps", a->sweeps, "descent passes at most")->check(CLI::Range(0, 100000));
  cmd->add_option("--seed", a->seed, "random seed of the descent directions");
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->callback([&action, a] {
    action = [a] {
      const auto t0 = std::chrono::steady_clock::now();
      io::require_output_folder(a->out);
      const Input input = load_input(a->path);
      const io::LoadedMesh& in = input.loaded;
      const RepairResult& prepared = input.prepared;
      const TriMesh& mesh = prepared.mesh;
      const Connectivity conn(mesh.F, mesh.n_vertices());

      const RegionSets sets = a->regions.resolve(in, prepared);
      if (sets.adjust.empty() && sets.fixed.empty())
        throw InvalidInput("selection is empty: give --selection, --labels or a selector (--adjust-sharp, --adjust-sphere, --fixed-sphere)");
      int n_both = 0;
      const std::vector<Region> base_labels = region_labels(sets, mesh.n_faces(), &n_both);
      if (n_both > 0) std::cerr << "uvbrush: " << n_both << " face(s) are in both regions; they are fixed\n";

      // The initial map: the given one, or exactly what `uvbrush param` computes.
      ParamResult initial;
      std::vector<Region> labels;
      if (!a->init.empty()) {
        const io::LoadedMesh init = io::load_mesh(a->init);
        if (!init.uv) throw InvalidInput(a->init + ": has no UV coordinates on every face");
        if (init.mesh.n_vertices() < mesh.n_vertices() || init.mesh.n_faces() < mesh.n_faces() ||
            !(init.mesh.V.topRows(mesh.n_vertices()) == mesh.V) || !(init.mesh.F.topRows(mesh.n_faces()) == mesh.F))
          throw InvalidInput(a->init + ": is not a map of " + a->path + " (vertices or faces differ)");
        std::string warning;
        initial = chart_from_uv(init.mesh, *init.uv, &warning);
        if (!warning.empty()) std::cerr << "uvbrush: " << warning << "\n";
        labels.assign(init.mesh.n_faces(), Region::None);
        std::copy(base_labels.begin(), base_labels.end(), labels.begin());
        label_appended_faces(init.mesh, mesh.n_faces(), labels);
      } else {
        initial = parameterize(mesh);
        labels.resize(initial.mesh.n_faces());
        for (int f = 0; f < initial.mesh.n_faces(); ++f) labels[f] = base_labels[initial.face_parent[f]];
      }
      AssistOptions o;
      o.solver = parse_assist_solver(a->solver);
      o.strength = a->strength;
      o.descent.max_sweeps = a->sweeps;
      o.descent.seed = a->seed;
      o.descent.gradient_direction = a->direction == "gradient";
      o.spring.eta = a->spring_eta;
      static const bool tty = ::isatty(2);
      if (!a->json && tty)
        o.descent.on_sweep = [](int pass, double E) { std::cerr << "\rdescent sweep " << pass << "  Ew " << E << "      " << std::flush; };
      const AssistResult r = assist(initial, labels, mesh.n_vertices(), o);
      if (!a->json && tty) std::cerr << "\n";
      for (const std::string& w : r.warnings) std::cerr << "uvbrush: warning: " << w << "\n";
      io::write_obj(a->out, initial.mesh, &r.uv);
      const double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      nlohmann::json j = io::to_json(r, initial);
      j["solver"] = a->solver;
      j["strength"] = a->strength;
      j["time_ms"] = total;
      if (a->json) {
        print_json(j);
      } else {
        std::cout << "wrote " << a->out << "\n  L2 stretch " << initial.metrics.l2_stretch << " -> " << r.metrics.l2_stretch
                  << ", flipped " << r.metrics.flipped << "\n  R_a: " << r.adjust.faces << " faces, density "
                  << r.adjust.density_before << " -> " << r.adjust.density_after << "\n  R_f: " << r.fixed.faces
                  << " faces, max UV change " << r.fixed.max_uv_change << "\n  " << total << " ms\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
