#include "common.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"

namespace uvbrush::cli {

void add_metrics(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("metrics", "Stretch and distortion of the UV map of a mesh (OBJ vt, glTF TEXCOORD_0, PLY s t)");
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("MESH_WITH_UVS", *path, "OBJ with vt coordinates on every face")->required();
  cmd->add_flag("--json", *json, "print one JSON object on stdout");
  cmd->callback([&action, path, json] {
    action = [path, json] {
      const io::LoadedMesh in = read_mesh(*path);
      require_uv(in, *path);
      const UvMetrics m = uv_metrics(in.mesh, *in.uv);
      const nlohmann::json j = io::to_json(m);
      if (*json) {
        print_json(j);
      } else {
        for (auto it = j.begin(); it != j.end(); ++it) std::cout << "  " << it.key() << " " << it.value() << "\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
