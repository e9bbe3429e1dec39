#include "session.h"

#include "uvbrush/io/json.h"

namespace uvbrush::server {
namespace detail {

std::shared_ptr<const Model> make_model(io::LoadedMesh loaded, const std::string& name,
                                        int max_faces) {
  if (loaded.mesh.n_faces() > max_faces)
    throw HttpError(413, name + ": " + std::to_string(loaded.mesh.n_faces()) +
                             " faces, the server takes at most " + std::to_string(max_faces));
  auto m = std::make_shared<Model>();
  m->name = name;
  m->format = loaded.format;
  m->mesh = std::move(loaded.mesh);
  m->uv = std::move(loaded.uv);
  return m;
}

}  // namespace detail

using namespace detail;

void Api::Session::reset_model(std::shared_ptr<const Model> m) {
  reset_model(m, Project(m->mesh));  // validates and repairs (InvalidInput names the problem)
}

void Api::Session::reset_model(std::shared_ptr<const Model> m, Project p) {
  auto project_of = std::make_shared<Project>(std::move(p));
  if (m->info.is_null()) {
    json info = io::to_json(project_of->mesh(), project_of->prepared().report);
    info["name"] = m->name;
    info["format"] = m->format;
    info["repairs"] = project_of->prepared().repairs;
    info["input_faces"] = m->mesh.n_faces();
    info["has_uv"] = m->uv.has_value();  // POST /api/jobs/param {"init": "file"} starts from them
    // The up axis a viewer should start with: Z when the model is clearly tallest along Z (scans
    // from Z-up tools), else Y.
    const Eigen::Vector3d ext = m->mesh.V.colwise().maxCoeff() - m->mesh.V.colwise().minCoeff();
    info["up"] = m->mesh.n_vertices() > 0 && ext.z() > 1.2 * ext.y() && ext.z() >= ext.x() ? "z" : "y";
    auto with_info = std::make_shared<Model>(*m);
    with_info->info = std::move(info);
    m = std::move(with_info);
  }
  model = std::move(m);
  project = std::move(project_of);
  initial_summary = nullptr;
  assisted.reset();
  summaries.clear();
  remeshes.clear();
  remesh_kept.clear();
  selection = {};
}

}  // namespace uvbrush::server
