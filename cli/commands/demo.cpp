#include <filesystem>

#include "common.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline.h"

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
      ParamOptions o;
      o.on_progress = progress_line;
      const ParamResult r = parameterize(cube, o);
      io::write_obj(*out + "/cube_param.obj", r.mesh, &r.uv);
      j["param"] = io::to_json(r.metrics);
      j["param"]["cut_percent"] = r.cut.cut_percent;
      j["param"]["cut_edges"] = r.cut.cut_edges;
      j["param"]["augment_iterations"] = r.cut.augment_iterations;
      j["param"]["time_ms"] = r.time_ms;
      std::cout << "demo: initial map of the cube: L2 stretch " << r.metrics.l2_stretch << ", flipped "
                << r.metrics.flipped << ", cut " << r.cut.cut_percent << "% of edge length -> " << *out
                << "/cube_param.obj\n";
      io::write_file_atomic(*out + "/report.json", j.dump(2) + "\n");
      std::cout << "demo: wrote " << cube_path << " (" << cube.n_vertices() << " vertices, " << cube.n_faces()
                << " faces, genus " << report.genus.value_or(-1) << ") and report.json to " << *out << "\n";
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
