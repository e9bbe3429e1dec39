#include "common.h"
#include "uvbrush/pipeline/project.h"
#include "region_args.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/render.h"
#include "uvbrush/mesh/validate.h"

namespace uvbrush::cli {

void add_render(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("render", "Headless pictures: UV layout by region and stretch, checkerboard, wireframe");
  struct Args {
    std::string path, prefix;
    RegionArgs regions;
    int size = 800, checks = 16;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("MESH", a->path, "mesh (with UVs for the layout and checkerboard pictures)")->required();
  cmd->add_option("-o,--output", a->prefix, "output prefix: PREFIX_uv_regions.png, _uv_stretch.png, _checker.png, _3d.png, _wire.png")
      ->required();
  cmd->add_option("--size", a->size, "image size in pixels")->check(CLI::Range(64, 8192));
  cmd->add_option("--checks", a->checks, "checkerboard squares per UV unit")->check(CLI::Range(1, 1024));
  a->regions.add_to(cmd);
  cmd->callback([&action, a] {
    action = [a] {
      io::require_output_folder(a->prefix + "_3d.png");
      const io::LoadedMesh in = read_mesh(a->path);
      // Regions need the mesh's project (repairs, face ids); plain pictures take any mesh.
      const RegionSets sets = a->regions.given() ? a->regions.resolve(Project(in.mesh, globals().repairs)) : RegionSets{};
      const Eigen::MatrixX3i rc = io::region_colors(region_labels(sets, in.mesh.n_faces()));
      std::vector<std::string> written;
      auto write = [&](const std::string& suffix, const io::Image& im) {
        io::write_png(a->prefix + suffix, im);
        written.push_back(a->prefix + suffix);
      };
      write("_3d.png", io::render_mesh(in.mesh, {.face_rgb = &rc}, a->size, a->size));
      write("_wire.png", io::render_mesh(in.mesh, {.face_rgb = &rc, .wireframe = true}, a->size, a->size));
      if (in.uv) {
        write("_uv_regions.png", io::render_uv_layout(*in.uv, rc, a->size));
        write("_uv_stretch.png", io::render_uv_layout(*in.uv, io::stretch_colors(in.mesh, *in.uv), a->size));
        write("_checker.png", io::render_mesh(in.mesh, {.checker_uv = &*in.uv, .checks = a->checks}, a->size, a->size));
      }
      for (const auto& w : written) std::cout << "wrote " << w << "\n";
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
