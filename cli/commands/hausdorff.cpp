#include "common.h"
#include "uvbrush/io/json.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/metrics/hausdorff.h"

namespace uvbrush::cli {

nlohmann::json hausdorff_json(const HausdorffResult& r) { return io::to_json(r); }

void add_hausdorff(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("hausdorff", "Metro-style distances between two meshes");
  struct Args {
    std::string a, b, faces_a;
    long samples = 0;
    bool metro_full = false;
    int refine_faces = HausdorffOptions{}.refine_faces;
    std::uint64_t seed = 1;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("A", a->a, "first mesh (the original: its diagonal normalises the percentages)")->required();
  cmd->add_option("B", a->b, "second mesh")->required();
  cmd->add_option("--faces-a", a->faces_a, "selection JSON: sample A only on its \"adjust\" faces (one-sided A -> B)");
  cmd->add_option("--samples", a->samples, "area samples per direction (default 10 x max faces, at most 2^20)")->check(CLI::Range(0L, 2000000000L));
  cmd->add_flag("--metro-full", a->metro_full, "Metro's full 10 x max faces samples per direction, without the 2^20 cap");
  cmd->add_option("--refine-faces", a->refine_faces, "faces of the largest distances sampled again densely for the max (0 = off)")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "sampling seed");
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->callback([&action, a] {
    action = [a] {
      const io::LoadedMesh A = read_mesh(a->a), B = read_mesh(a->b);
      HausdorffOptions o;
      o.samples = a->samples;
      if (a->metro_full) o.max_samples = static_cast<long>(1e8);
      o.refine_faces = a->refine_faces;
      o.seed = a->seed;
      if (!a->faces_a.empty()) {
        o.faces_a = io::read_selection(a->faces_a).adjust;
        if (o.faces_a.empty()) throw InvalidInput(a->faces_a + ": has no \"adjust\" faces to sample");
      }
      const HausdorffResult r = hausdorff(A.mesh, B.mesh, o);
      const nlohmann::json j = hausdorff_json(r);
      if (a->json) {
        print_json(j);
      } else {
        std::cout << "max " << r.max << " (" << 100 * r.max / r.diag << "% of diag), mean " << r.mean << " ("
                  << 100 * r.mean / r.diag << "%), rms " << r.rms << "\n  A->B max " << r.a_to_b.max << " mean "
                  << r.a_to_b.mean << "\n  B->A max " << r.b_to_a.max << " mean " << r.b_to_a.mean << "\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
