// `uvbrush remesh`: a square map read back from a file becomes a Project's initial map; one
// Project::remesh() (re-quantised for --grid when needed), the files and the report.
#include <filesystem>

#include "common.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::cli {

void add_remesh(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("remesh", "Geometry-image remesh of a square UV map (one per part of an atlas), stitched along the cut");
  struct Args {
    std::string path, out, image, raw;
    RemeshOptions options;
    bool json = false, no_hausdorff = false, force = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("PARAM", a->path, "a map written by uvbrush param / assist (OBJ, GLB, glTF or PLY): one square chart, or an atlas of parts")->required();
  cmd->add_option("--grid", a->options.grid, "geometry image size n (n x n samples); any n: the map is re-quantised when its boundary does not fit")
      ->capture_default_str();
  cmd->add_option("-o,--output", a->out, "stitched remesh with its grid UVs: .obj, .glb, .gltf or .ply")->required();
  cmd->add_option("--image", a->image, "also write the geometry image, by its extension: .png (16-bit, + .json box, .f32 raw floats, .normals.png) or .exr (32-bit float positions, + .normals.exr)");
  cmd->add_option("--raw", a->raw, "also write the raw n x n grid mesh (before stitching)");
  cmd->add_flag("--no-hausdorff", a->no_hausdorff, "skip the Metro distance between the map's mesh and the remesh");
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->add_flag("--force", a->force, "overwrite an output that is one of the inputs");
  cmd->callback([&action, a] {
    action = [a] {
      RemeshOptions o = a->options;
      if (a->no_hausdorff) o.evaluate = false;
      check_options(o);
      require_one_stdout_use(a->out, a->json);
      io::require_output_folder(a->out);
      for (const std::string& out : {a->out, a->raw}) io::check_writable_mesh_path(out);
      if (!a->image.empty()) io::check_geometry_image_path(a->image);
      for (const std::string& out : {a->out, a->raw, a->image}) require_not_an_input(out, {a->path}, a->force);
      const io::LoadedMesh in = read_mesh(a->path);
      require_uv(in, a->path);
      Project project(in.mesh, globals().repairs);
      project.adopt_map(in.mesh, *in.uv);
      const auto r = project.remesh(MapSlot::Initial, o);
      for (const std::string& w : r->warnings) std::cerr << "uvbrush: warning: " << w << " (try a larger --grid)\n";
      write_output_mesh(a->out, r->remesh.stitched, &r->remesh.stitched_uv);
      if (!a->raw.empty()) io::write_mesh(a->raw, r->remesh.raw);
      if (!a->image.empty() && r->parts.size() > 1) {  // one geometry image per part: IMAGE_partK.ext
        const std::filesystem::path img(a->image);
        for (size_t p = 0; p < r->parts.size(); ++p) {
          const std::string path = (img.parent_path() / (img.stem().string() + "_part" + std::to_string(p) + img.extension().string())).string();
          io::write_geometry_image_file(path, r->parts[p]->remesh.image);
          if (!globals().quiet) std::cerr << "wrote " << path << "\n";
        }
      } else if (!a->image.empty()) {
        io::write_geometry_image_file(a->image, r->remesh.image);
      }
      const nlohmann::json j = io::to_json(*r);
      if (a->json) {
        print_json(j);
      } else if (!globals().quiet) {
        summary_stream(a->out) << "wrote " << a->out << ": raw " << r->remesh.raw.n_vertices() << " V / " << r->remesh.raw.n_faces()
                  << " F, stitched " << r->remesh.stitched.n_vertices() << " V / " << r->remesh.stitched.n_faces()
                  << " F, manifold " << r->check.manifold << ", genus " << j["genus"] << ", "
                  << (r->fit == GridFit::Requantize ? "re-quantised (max UV displacement " + std::to_string(r->max_uv_displacement) + ")"
                                                     : std::string("exact fit (UV displacement 0)"))
                  << (r->hausdorff ? ", Hausdorff max " + std::to_string(r->hausdorff->max) + " mean " + std::to_string(r->hausdorff->mean) : "")
                  << ", " << j["time_ms"] << " ms\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
