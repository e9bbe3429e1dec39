#include <chrono>

#include "common.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/remesh/geometry_image.h"

namespace uvbrush::cli {

void add_remesh(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("remesh", "Geometry-image remesh of a square UV map, stitched along the cut");
  struct Args {
    std::string path, out, image, raw;
    int grid = 64;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("PARAM", a->path, "OBJ with one square chart (uvbrush param / assist output)")->required();
  cmd->add_option("--grid", a->grid, "geometry image size n (n x n samples)")->check(CLI::Range(2, 8193));
  cmd->add_option("-o,--output", a->out, "stitched remesh OBJ")->required();
  cmd->add_option("--image", a->image, "also write the geometry image: 16-bit PNG + .json sidecar (box), .f32 raw floats");
  cmd->add_option("--raw", a->raw, "also write the raw n x n grid mesh (before stitching)");
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->callback([&action, a] {
    action = [a] {
      const auto t0 = std::chrono::steady_clock::now();
      io::require_output_folder(a->out);
      const io::LoadedMesh in = io::load_mesh(a->path);
      if (!in.uv) throw InvalidInput(a->path + ": has no UV coordinates on every face");
      const RemeshResult r = remesh_geometry_image(in.mesh, *in.uv, a->grid);
      io::write_obj(a->out, r.stitched);
      if (!a->raw.empty()) io::write_obj(a->raw, r.raw);
      if (!a->image.empty()) io::write_geometry_image(a->image, r.image);
      const MeshReport rep = validate(r.stitched);
      const MeshReport in_rep = validate(in.mesh);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      nlohmann::json j{{"n", a->grid},
                       {"raw_vertices", r.raw.n_vertices()},
                       {"raw_faces", r.raw.n_faces()},
                       {"vertices", r.stitched.n_vertices()},
                       {"faces", r.stitched.n_faces()},
                       {"dropped_faces", r.dropped_faces},
                       {"tips", r.tips},
                       {"fallback_samples", r.image.fallback_samples},
                       {"manifold", rep.manifold},
                       {"components", rep.components},
                       {"boundary_loops", rep.boundary_loops ? nlohmann::json(*rep.boundary_loops) : nlohmann::json(nullptr)},
                       {"genus", rep.genus ? nlohmann::json(*rep.genus) : nlohmann::json(nullptr)},
                       {"input_genus", in_rep.genus ? nlohmann::json(*in_rep.genus) : nlohmann::json(nullptr)},
                       {"time_ms", ms}};
      nlohmann::json problems = nlohmann::json::array();
      for (const auto& p : rep.problems) problems.push_back(p.message);
      j["problems"] = problems;
      if (a->json) {
        print_json(j);
      } else {
        std::cout << "wrote " << a->out << ": raw " << r.raw.n_vertices() << " V / " << r.raw.n_faces() << " F, stitched "
                  << r.stitched.n_vertices() << " V / " << r.stitched.n_faces() << " F, manifold " << rep.manifold
                  << ", genus " << j["genus"] << ", " << ms << " ms\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
