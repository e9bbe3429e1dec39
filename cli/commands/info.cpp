#include "common.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/validate.h"

namespace uvbrush::cli {

void add_info(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("info", "Counts, topology and problems of a mesh");
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("MESH", *path, "mesh file (.obj .off .ply .stl .gltf .glb)")->required();
  cmd->add_flag("--json", *json, "print one JSON object on stdout");
  cmd->callback([&action, path, json] {
    action = [path, json] {
      const io::LoadedMesh in = read_mesh(*path);
      const MeshReport report = validate(in.mesh);
      nlohmann::json j = io::to_json(in.mesh, report);
      j["format"] = in.format;
      j["welded_vertices"] = in.welded_vertices;
      j["polygons_split"] = in.polygons_split;
      j["has_uv"] = in.uv.has_value();
      if (*json) {
        print_json(j);
      } else {
        std::cout << *path << " (" << in.format << ")\n"
                  << "  vertices        " << j["vertices"] << "\n  faces           " << j["faces"]
                  << "\n  components      " << j["components"] << "\n  boundary loops  " << j["boundary_loops"]
                  << "\n  genus           " << j["genus"] << "\n  manifold        " << j["manifold"]
                  << "\n  bbox diagonal   " << j["bbox_diagonal"] << "\n  welded vertices " << in.welded_vertices << "\n";
        for (const auto& p : j["problems"]) std::cout << "  problem: " << p.get<std::string>() << "\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
