#include "common.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"

namespace uvbrush::cli {

void add_generate(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("generate", "Write a built-in test shape");
  auto shape = std::make_shared<std::string>();
  auto n = std::make_shared<int>(kDefaultShapeResolution);
  auto out = std::make_shared<std::string>();
  auto genus = std::make_shared<int>(kDefaultShapeGenus);
  cmd->add_option("SHAPE", *shape, "cube, torus, sphere, grid or holes (a slab of genus --genus)")
      ->required()
      ->check(CLI::IsMember({"cube", "torus", "sphere", "grid", "holes"}));
  cmd->add_option("--genus", *genus, "holes: the genus")->check(CLI::Range(1, kMaxShapeGenus))->capture_default_str();
  cmd->add_option("--n", *n, "resolution: quads per cube face side, torus segments, sphere octant subdivisions, quads per holes cell side")
      ->check(CLI::Range(1, 2000));
  cmd->add_option("-o,--output", *out, "output OBJ")->required();
  cmd->callback([&action, shape, n, out, genus] {
    action = [shape, n, out, genus] {
      const TriMesh m = generate_shape(*shape, *n, *genus);
      io::write_obj(*out, m);
      std::cerr << "wrote " << *out << ": " << m.n_vertices() << " vertices, " << m.n_faces() << " faces\n";
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
