#pragma once

// Internal: a browser tab's state: a core Project plus the job and the summaries the UI shows.

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "request.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::server {
namespace detail {

/// A mesh as uploaded: its name and what the UI shows of it. Each session has its own Project.
struct Model {
  std::string name, format;
  TriMesh mesh;  // as loaded
  std::optional<UvMap> uv;  // the file's own per-corner UVs, when every face has them
  json info;
};

std::shared_ptr<const Model> make_model(io::LoadedMesh loaded, const std::string& name,
                                        int max_faces);

struct JobState {
  int id = 0;
  std::string kind, state = "idle", stage, error;
  double progress = 0;
  json result;
  Clock::time_point start{};
  double elapsed_ms = 0;
  std::shared_ptr<std::atomic<bool>> cancel;
};

}  // namespace detail

struct Api::Session {
  using json = detail::json;
  using Clock = detail::Clock;

  std::string id;
  std::mutex mutex;  // guards everything below (the project guards its own results)
  Clock::time_point last_used = Clock::now();
  std::shared_ptr<const detail::Model> model;
  std::shared_ptr<Project> project;  // the pipeline: maps, caches, spring preview
  json initial_summary;
  std::optional<MapSlot> assisted;  // the slot "assisted" names: the last assist or preview
  std::map<MapSlot, json> summaries;  // descent / spring / preview -> summary (each slot is kept)
  std::map<MapSlot, json> remeshes;   // slot -> remesh summary (the meshes live in the project)
  RegionSets selection;  // input-face ids, the last one the client sent
  MemoryBudget::Hold resident;                           // the mesh, Project and maps (kSessionBytesPerFace)
  std::map<MapSlot, MemoryBudget::Hold> remesh_kept;  // per kept remesh
  /// What this tab keeps resident (its mesh and remeshes): released when it loads another mesh.
  std::size_t resident_bytes() const {
    std::size_t n = resident.bytes();
    for (const auto& [k, h] : remesh_kept) n += h.bytes();
    return n;
  }
  detail::JobState job;
  int next_job = 1;

  /// A new mesh: its own Project (validated and repaired), every map and summary dropped.
  void reset_model(std::shared_ptr<const detail::Model> m);
  /// The same with a project of that mesh made already (the server's startup mesh).
  void reset_model(std::shared_ptr<const detail::Model> m, Project project);
  /// A `which` of the API: initial, descent, spring, preview, or assisted (the last of the
  /// three). Throws 400 on another word and 409 when that map does not exist yet.
  MapSlot slot_of_which(const std::string& which) const {
    if (which == "initial") return MapSlot::Initial;
    if (which == "assisted") {
      if (!assisted) throw detail::HttpError(409, "run the assisted map first");
      return *assisted;
    }
    if (which != "descent" && which != "spring" && which != "preview")
      throw detail::HttpError(400, "which: '" + which + "' is not initial, assisted, descent, spring or preview");
    const MapSlot slot = parse_map_slot(which);
    if (!summaries.count(slot))
      throw detail::HttpError(409, which == "preview" ? std::string("paint with the live preview on first")
                                                      : "run the assisted map with the " + which + " solver first");
    return slot;
  }
  /// The summary of a slot (initial or assisted); null when there is none.
  const json& summary_of(MapSlot slot) const {
    static const json none;
    if (slot == MapSlot::Initial) return initial_summary;
    const auto it = summaries.find(slot);
    return it == summaries.end() ? none : it->second;
  }
};

}  // namespace uvbrush::server
