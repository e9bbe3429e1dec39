// The long-running work of a session: map, assist and remesh jobs on their own threads.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "api_impl.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::server {

using namespace detail;

json Api::Impl::start_job(
    const std::shared_ptr<Session>& s, const std::string& kind, MemoryBudget::Hold hold,
    std::function<json(const std::function<void(const std::string&, double)>&, MemoryBudget::Hold&)> work) {
  require_idle(*s);
  if (running.fetch_add(1) >= options.max_jobs) {
    running.fetch_sub(1);
    throw HttpError(429, "server busy: " + std::to_string(options.max_jobs) +
                             " jobs are running; try again shortly");
  }
  auto cancel = std::make_shared<std::atomic<bool>>(false);
  s->job = JobState{};
  s->job.id = s->next_job++;
  s->job.kind = kind;
  s->job.state = "running";
  s->job.stage = "queued";
  s->job.start = Clock::now();
  s->job.cancel = cancel;
  const int id = s->job.id;
  const double limit = options.job_time_limit_s;
  const auto start = s->job.start;
  std::weak_ptr<Session> weak = s;
  auto progress = [weak, cancel, id, limit, start](const std::string& stage, double fraction) {
    if (cancel->load()) throw JobCancelled("cancelled");
    if (std::chrono::duration<double>(Clock::now() - start).count() > limit)
      throw JobCancelled("time limit of " + io::format_double(limit) + " s reached");
    if (auto sp = weak.lock()) {
      std::lock_guard lock(sp->mutex);
      if (sp->job.id == id)
        sp->job.stage = stage, sp->job.progress = std::clamp(fraction, 0.0, 1.0);
    }
  };
  std::thread([this, weak, work = std::move(work), progress, id, hold = std::move(hold)]() mutable {
    std::string state = "done", error;
    json result;
    try {
      result = work(progress, hold);
    } catch (const JobCancelled& e) {
      state = "cancelled", error = e.what();
    } catch (const InvalidInput& e) {
      state = "failed", error = std::string("invalid input: ") + e.what() + hint_text(e.hint);
    } catch (const SolverFailure& e) {
      state = "failed", error = std::string("solver failure: ") + e.what() + hint_text(e.hint);
    } catch (const HttpError& e) {
      state = "failed", error = e.what();
    } catch (const std::bad_alloc&) {
      state = "failed", error = "out of memory";
    } catch (const std::exception& e) {
      state = "failed", error = e.what();
    }
    if (auto sp = weak.lock()) {
      std::lock_guard lock(sp->mutex);
      if (sp->job.id == id) {
        sp->job.state = state;
        sp->job.error = error;
        sp->job.result = result;
        sp->job.progress = state == "done" ? 1.0 : sp->job.progress;
        sp->job.elapsed_ms = ms_since(sp->job.start);
      }
    }
    hold.release();
    // Notify under the lock: once it is released the destructor may free this Impl.
    std::lock_guard lock(jobs_mutex);
    running.fetch_sub(1);
    jobs_done.notify_all();
  }).detach();
  return job_json(s->job);
}

json Api::Impl::job_json(const JobState& job) {
  json j{{"id", job.id},
         {"kind", job.kind},
         {"state", job.state},
         {"stage", job.stage},
         {"progress", job.progress}};
  j["elapsed_ms"] = job.state == "running" ? ms_since(job.start) : job.elapsed_ms;
  if (!job.error.empty()) j["error"] = job.error;
  if (!job.result.is_null()) j["result"] = job.result;
  return j;
}

json Api::Impl::initial_summary(const ParamResult& r, const ParamOptions& po, const Project& project) {
  json j = io::to_json(r, po);
  if (r.was_cut)
    j["cut"] = {{"cut_edges", r.cut.cut_edges},
                {"cut_percent", r.cut.cut_percent},
                {"augment_iterations", r.cut.augment_iterations}};
  j["assist_ready"] = r.metrics.flipped == 0 && project.parts() == 1;  // what assist() and the preview need
  j["grids"] = json::array();
  j["geometry_image"] = nullptr;  // null when the map serves geometry images, else the core's reason
  try {
    const GridSupport g = project.grid_support();  // the core says which sizes the map (or atlas) serves
    j["grid_support"] = io::to_json(g);
    j["grids"] = g.suggested();
  } catch (const InvalidInput& e) {  // no chart on the square: no geometry image
    j["geometry_image"] = e.what();
  }

  return j;
}

json Api::Impl::param_job(const std::shared_ptr<Session>& s, const json& body0) {
  // {"init": "file"}: the file's own UVs are the initial map (the CLI's --init), when the core
  // takes them (one chart on the square); its refusal names why.
  json body = body0;
  std::shared_ptr<const Model> adopt;
  if (body.is_object() && body.contains("init")) {
    if (!body["init"].is_string() || body["init"] != "file")
      throw HttpError(400, "init: only \"file\" (the mesh's own UVs) is known");
    if (!s->model->uv)
      throw HttpError(409, s->model->name + " has no UVs of its own (every face needs them: OBJ vt, glTF TEXCOORD_0, PLY s t)");
    body.erase("init");
    if (!body.empty()) throw HttpError(400, "init: \"file\" takes no other settings (they are the map's own)");
    adopt = s->model;
  }
  ParamOptions po = options_from([&] { return io::param_options_from_json(body); });
  auto project = s->project;
  const std::weak_ptr<Session> weak = s;
  // With avoid_edges a genus >= 1 map may also compute the map without them and a softer one, and
  // hold them while it compares (Project::map).
  const std::size_t per_face = kMapJobBytesPerFace * (po.cut.avoid_edges.empty() ? 1 : 2);
  MemoryBudget::Hold hold = reserve(static_cast<std::size_t>(project->mesh().n_faces()) * per_face, "this map");
  return start_job(s, "param", std::move(hold), [project, po, weak, adopt](const auto& progress, MemoryBudget::Hold&) mutable {
    const auto t0 = Clock::now();
    progress("cut", 0);
    po.cut.on_augment = [&](int step, double) {
      progress("cut: augmentation step " + std::to_string(step),
               0.05 + 0.4 * std::min(1.0, step / 20.0));
    };
    po.cut.on_progress = [&](const std::string& stage, double f) { progress(stage, 0.05 + 0.4 * f); };
    po.stretch.on_round = [&](int round, double, bool) {
      progress("Yoshizawa round " + std::to_string(round),
               0.5 + 0.45 * std::min(1.0, round / 30.0));
    };
    std::shared_ptr<const ParamResult> r;
    if (adopt) {
      progress("reading the file's UVs", 0.1);
      try {
        r = project->adopt_map(adopt->mesh, *adopt->uv);
      } catch (const InvalidInput& e) {
        throw InvalidInput(std::string("the file's UVs cannot be the initial map: ") + e.what());
      }
    } else {
      r = project->map(po);
    }
    json j;
    try {
      progress("spring preview setup", 0.97);
      if (r->metrics.flipped == 0 && project->parts() == 1) project->prepare_preview();  // assist needs one part
      j = initial_summary(*r, po, *project);
      j["from_file"] = adopt != nullptr;
      for (const auto& w : project->warnings()) j["warnings"].push_back(w);
    } catch (...) {
      // The project holds the new map already: the session forgets the old map's summaries.
      if (auto sp = weak.lock()) {
        std::lock_guard lock(sp->mutex);
        sp->initial_summary = nullptr;
        sp->assisted.reset();
        sp->summaries.clear();
        sp->remeshes.clear();
        sp->remesh_kept.clear();
      }
      throw;
    }
    j["time_ms"] = ms_since(t0);
    if (auto sp = weak.lock()) {
      std::lock_guard lock(sp->mutex);
      if (sp->project != project) throw JobCancelled("the mesh changed while the map was computed");
      sp->initial_summary = j;
      sp->assisted.reset();
      sp->summaries.clear();
      sp->remeshes.clear();
      sp->remesh_kept.clear();
    }
    return j;
  });
}

json Api::Impl::assist_summary(const AssistResult& r, const ParamResult& initial,
                               const AssistOptions& o) {
  return io::to_json(r, initial, o);  // the CLI's `assist --json` keys
}

json Api::Impl::assist_job(const std::shared_ptr<Session>& s, json body) {
  if (!s->project->initial()) throw HttpError(409, "run the initial map first");
  if (body.contains("selection")) {
    s->selection = parse_selection(*s, body["selection"]);
    body.erase("selection");
  }
  AssistOptions o = options_from([&] { return io::assist_options_from_json(body); });
  const RegionSets sets = s->selection;
  if (sets.adjust.empty() && sets.fixed.empty())
    throw HttpError(400, "the selection is empty: paint R_a (or R_f) first");
  auto project = s->project;
  const std::weak_ptr<Session> weak = s;
  MemoryBudget::Hold hold = reserve(static_cast<std::size_t>(project->mesh().n_faces()) * kAssistJobBytesPerFace, "this assisted map");
  return start_job(s, "assist", std::move(hold), [project, sets, o, weak](const auto& progress, MemoryBudget::Hold&) mutable {
    progress(o.solver == AssistSolver::Descent ? "descent" : "spring", 0);
    const int sweeps = std::max(1, o.descent.global_steps + o.descent.max_sweeps);
    o.descent.on_sweep = [&](int pass, double) {
      progress("descent step " + std::to_string(pass), double(pass) / sweeps);
    };
    const auto initial = project->initial();
    const auto r = project->assist(sets, o);
    json j = assist_summary(*r, *initial, o);
    if (auto sp = weak.lock()) {
      std::lock_guard lock(sp->mutex);
      if (sp->project != project) throw JobCancelled("the mesh changed while this ran");
      const MapSlot slot = slot_of(o.solver);
      sp->assisted = slot;
      sp->summaries[slot] = j;
      sp->remeshes.erase(slot);
      sp->remesh_kept.erase(slot);
    }
    return j;
  });
}

json Api::Impl::remesh_job(const std::shared_ptr<Session>& s, const json& body0) {
  json body = body0;
  std::string which = "initial";
  if (body.contains("which")) {
    which = get_string(body, "which", "initial", {"initial", "assisted", "descent", "spring", "preview"});
    body.erase("which");
  }
  const auto initial = s->project->initial();
  if (!initial) throw HttpError(409, "run the initial map first");
  const MapSlot slot = s->slot_of_which(which);
  // The map this remesh is of: a later assist or preview of the same slot drops the result.
  const std::shared_ptr<const AssistResult> map = slot == MapSlot::Initial ? nullptr : s->project->assisted(slot);
  if (!s->initial_summary.is_object()) throw HttpError(409, "the initial map is not ready yet");
  if (s->initial_summary.value("domain", "square") != "square")
    throw HttpError(409, "geometry images need a square map");
  RemeshOptions o = options_from([&] { return io::remesh_options_from_json(body); });
  if (o.hausdorff.samples > options.max_samples)
    throw HttpError(400, "samples: " + std::to_string(o.hausdorff.samples) +
                             " is above this server's limit " +
                             std::to_string(options.max_samples));
  if (o.grid > options.max_grid)
    throw HttpError(400, "grid: " + std::to_string(o.grid) + " is above this server's limit " +
                             std::to_string(options.max_grid));
  const GridSupport support = s->project->grid_support();
  if (support.fit(o.grid) == GridFit::TooCoarse)
    throw HttpError(400,
                    "grid " + std::to_string(o.grid) +
                        " is too coarse for this cut: the smallest size this map supports is " +
                        std::to_string(support.min_grid));
  // --max-faces bounds what a remesh makes, as it bounds what is uploaded (a 2049 grid of a
  // 400-face sphere asked 4.3 GB for its 8.4M faces).
  const std::size_t out_faces = 2 * static_cast<std::size_t>(o.grid - 1) * static_cast<std::size_t>(o.grid - 1);
  if (out_faces > static_cast<std::size_t>(options.max_faces))
    throw HttpError(413, "grid " + std::to_string(o.grid) + " makes " + std::to_string(out_faces) +
                             " faces, more than this server's limit of " + std::to_string(options.max_faces));
  // (The tab's kept remesh of this kind lives until this one replaces it: it still counts.)
  MemoryBudget::Hold hold = reserve(out_faces * kRemeshJobBytesPerFace, "this remesh");
  auto project = s->project;
  const RegionSets sets = s->selection;
  const std::weak_ptr<Session> weak = s;
  return start_job(s, "remesh", std::move(hold),
                   [project, sets, slot, which, map, o, weak, out_faces](const auto& progress, MemoryBudget::Hold& hold) mutable {
                     o.on_progress = progress;
                     const auto r = project->remesh(slot, o, sets);
                     json j = io::to_json(*r);
                     j["which"] = which;          // as asked ("assisted" stays "assisted")
                     j["slot"] = to_string(slot);  // the slot it is of
                     if (auto sp = weak.lock()) {
                       std::lock_guard lock(sp->mutex);
                       if (sp->project != project || (slot != MapSlot::Initial && project->assisted(slot) != map))
                         throw JobCancelled("the map changed while this ran");
                       json kept = j;
                       kept["which"] = to_string(slot);  // the session's copy names its slot ("assisted" moves on)
                       sp->remeshes[slot] = std::move(kept);
                       sp->remesh_kept[slot] = hold.take(out_faces * kRemeshKeptBytesPerFace);  // the session keeps it
                     }
                     return j;
                   });
}

}  // namespace uvbrush::server
