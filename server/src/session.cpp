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
  return m;
}

}  // namespace detail

using namespace detail;

void Api::Session::reset_model(std::shared_ptr<const Model> m) {
  auto project_of =
      std::make_shared<Project>(m->mesh);  // validates and repairs (InvalidInput names the problem)
  json info = io::to_json(project_of->mesh(), project_of->prepared().report);
  info["name"] = m->name;
  info["format"] = m->format;
  info["repairs"] = project_of->prepared().repairs;
  info["input_faces"] = m->mesh.n_faces();
  auto with_info = std::make_shared<Model>(*m);
  with_info->info = std::move(info);
  model = std::move(with_info);
  project = std::move(project_of);
  initial_summary = nullptr;
  assisted.reset();
  assisted_summary = nullptr;
  remeshes.clear();
  selection = {};
}

}  // namespace uvbrush::server
