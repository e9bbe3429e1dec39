#include <chrono>

#include "common.h"
#include "uvbrush/cut/cut_to_disk.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::cli {

void add_cut(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("cut", "Cut a mesh into one topological disk and write the sliced disk");
  struct Args {
    std::string path, out;
    bool json = false, augment = false, no_augment = false, force = false;
    CutOptions options;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("MESH", a->path, "input mesh")->required();
  cmd->add_option("-o,--output", a->out, "output mesh of the opened disk (wedges as vertices): .obj, .glb, .gltf or .ply")->required();
  cmd->add_option("--max-augment", a->options.max_augment, "cut augmentation steps at most")->capture_default_str();
  cmd->add_option("--seed-face", a->options.seed_face, "face the peeling starts from")->capture_default_str();
  cmd->add_option("--coarse-above", a->options.coarse_above, "meshes with more faces plan the augmentation on a coarse copy (faster at 1M faces; -1 = off, 0 = always)")
      ->capture_default_str();
  cmd->add_option("--coarse-faces", a->options.coarse_faces, "faces of that coarse copy")->capture_default_str();
  cmd->add_flag("--augment", a->augment, "force cut augmentation (also on single-loop disks)");
  cmd->add_flag("--no-augment", a->no_augment, "no cut augmentation");
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->add_flag("--force", a->force, "overwrite an output that is one of the inputs");
  cmd->callback([&action, a] {
    action = [a] {
      const auto t0 = std::chrono::steady_clock::now();
      require_one_stdout_use(a->out, a->json);
      io::require_output_folder(a->out);
      io::check_writable_mesh_path(a->out);
      require_not_an_input(a->out, {a->path}, a->force);
      CutOptions o = a->options;
      if (a->augment) o.augment = 1;
      if (a->no_augment) o.augment = 0;
      ParamOptions po;
      po.cut = o;
      check_options(po);  // the cut's ranges are the map's
      const Input input = load_input(a->path);
      const RepairResult& prepared = input.prepared();
      const Connectivity conn(prepared.mesh.F, prepared.mesh.n_vertices());
      if (!a->json && !globals().quiet) o.on_augment = [](int step, double l2) { std::cerr << "augment step " << step << ": circle L2 " << l2 << "\n"; };
      const CutResult r = cut_to_disk(prepared.mesh, conn, o);
      write_output_mesh(a->out, r.disk.mesh);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      nlohmann::json j{{"cut_edges", r.cut_edges},       {"cut_percent", r.cut_percent},
                       {"cut_nodes", r.cut_nodes},       {"cut_paths", r.cut_paths},
                       {"augment_iterations", r.augment_iterations}, {"augment_l2", r.augment_l2},
                       {"augment_coarse_faces", r.augment_coarse_faces},
                       {"disk_vertices", r.disk.mesh.n_vertices()}, {"disk_faces", r.disk.mesh.n_faces()},
                       {"time_ms", ms}};
      if (a->json) {
        print_json(j);
      } else if (!globals().quiet) {
        summary_stream(a->out) << "wrote " << a->out << ": " << r.cut_edges << " cut edges (" << r.cut_percent << "% of edge length), "
                  << r.cut_nodes << " nodes, " << r.cut_paths << " paths, " << r.augment_iterations
                  << " augmentation steps, " << ms << " ms\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
