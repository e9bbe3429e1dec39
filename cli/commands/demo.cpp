#include <filesystem>

#include "common.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"

namespace uvbrush::cli {

void add_demo(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("demo", "Run the pipeline on the generated cube (the seed thesis's Cube)");
  auto out = std::make_shared<std::string>("uvbrush-demo");
  cmd->add_option("--out", *out, "output folder (created)");
  cmd->callback([&action, out] {
    action = [out] {
      std::filesystem::create_directories(*out);
      const TriMesh cube = generate_cube(30);
      const std::string cube_path = *out + "/cube.obj";
      io::write_obj(cube_path, cube);
      const MeshReport report = validate(cube);
      nlohmann::json j;
      j["input"] = io::to_json(cube, report);
      io::write_file_atomic(*out + "/report.json", j.dump(2) + "\n");
      std::cout << "demo: wrote " << cube_path << " (" << cube.n_vertices() << " vertices, " << cube.n_faces()
                << " faces, genus " << report.genus.value_or(-1) << ") and report.json to " << *out << "\n";
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
