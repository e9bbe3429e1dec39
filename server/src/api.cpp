#include "uvbrush/server/api.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <list>
#include <new>
#include <random>
#include <sstream>
#include <thread>
#include <vector>

#include <malloc.h>

#include <nlohmann/json.hpp>

#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/remesh/geometry_image.h"

namespace uvbrush::server {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

/// A request the client got wrong: the status and the message the UI shows.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& m) : std::runtime_error(m), status(s) {}
};

/// Thrown from the pipeline's progress callbacks to stop a job.
struct JobCancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Messages echo what the client sent (names, parameters), which need not be UTF-8: invalid bytes
// become U+FFFD instead of an exception (fuzz_server found this).
std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

ApiResponse json_response(const json& j, int status = 200) {
  ApiResponse r;
  r.status = status;
  r.body = dump(j);
  return r;
}

// {"error": message, "type": ...}: the message for people, the type for programs (the types of
// io::error_type(), plus "request" for a malformed request and "cancelled").
ApiResponse error_response(int status, const std::string& message, const std::string& type = "request") {
  return json_response({{"error", message}, {"type", type}}, status);
}

// The server's wording of a core error hint: the web control that helps.
std::string hint_text(Hint h) {
  switch (h) {
    case Hint::None: return "";
    case Hint::CircleDomain: return " (choose the circle domain)";
    case Hint::AllowInsertion: return " (allow vertex insertion)";
    case Hint::LargerGrid: return " (choose a larger grid)";
    case Hint::AutoLuBackend: return " (use the automatic LU backend)";
  }
  return "";
}

// ---- binary frames ------------------------------------------------------------------------------
// "UVBF", u32 header length, the JSON header padded with spaces to 4 bytes, then the arrays of
// header.arrays ({name, type f32|u32|i32, count}) one after the other, little-endian, 4-aligned.
class Frame {
 public:
  explicit Frame(json header = json::object()) : header_(std::move(header)) { header_["arrays"] = json::array(); }
  void f32(const std::string& name, const std::vector<float>& a) { add(name, "f32", a.data(), a.size()); }
  void u32(const std::string& name, const std::vector<std::uint32_t>& a) { add(name, "u32", a.data(), a.size()); }
  void i32(const std::string& name, const std::vector<std::int32_t>& a) { add(name, "i32", a.data(), a.size()); }
  ApiResponse response() const {
    std::string head = dump(header_);
    head.resize((head.size() + 3) / 4 * 4, ' ');
    std::string out = "UVBF";
    const std::uint32_t n = static_cast<std::uint32_t>(head.size());
    out.append(reinterpret_cast<const char*>(&n), 4);
    out += head;
    out += data_;
    ApiResponse r;
    r.content_type = "application/octet-stream";
    r.body = std::move(out);
    return r;
  }

 private:
  void add(const std::string& name, const char* type, const void* p, std::size_t count) {
    header_["arrays"].push_back({{"name", name}, {"type", type}, {"count", count}});
    data_.append(static_cast<const char*>(p), count * 4);
  }
  json header_;
  std::string data_;
};

std::vector<float> positions_f32(const TriMesh& m) {
  std::vector<float> p(static_cast<std::size_t>(m.n_vertices()) * 3);
  for (int v = 0; v < m.n_vertices(); ++v)
    for (int c = 0; c < 3; ++c) p[3 * static_cast<std::size_t>(v) + c] = static_cast<float>(m.V(v, c));
  return p;
}

std::vector<std::uint32_t> faces_u32(const TriMesh& m) {
  std::vector<std::uint32_t> f(static_cast<std::size_t>(m.n_faces()) * 3);
  for (int i = 0; i < m.n_faces(); ++i)
    for (int c = 0; c < 3; ++c) f[3 * static_cast<std::size_t>(i) + c] = static_cast<std::uint32_t>(m.F(i, c));
  return f;
}

// Per-corner UVs (6 per face) and normalised per-face L2 stretch (1 = the mesh's ideal).
void add_uv_arrays(Frame& frame, const TriMesh& mesh, const UvMap& uv) {
  std::vector<float> c(static_cast<std::size_t>(uv.F_uv.rows()) * 6);
  for (int f = 0; f < uv.F_uv.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 2; ++d) c[6 * static_cast<std::size_t>(f) + 2 * k + d] = static_cast<float>(uv.uv(uv.F_uv(f, k), d));
  frame.f32("uv", c);
  const FaceStretch fs = face_stretch(mesh, uv);
  const double a3 = fs.area_3d.sum(), a2 = std::abs(fs.area_uv.sum());
  const double norm = a3 > 0 ? std::sqrt(a2 / a3) : 1;
  std::vector<float> s(static_cast<std::size_t>(fs.l2.size()));
  for (Eigen::Index f = 0; f < fs.l2.size(); ++f)
    s[static_cast<std::size_t>(f)] = fs.area_uv(f) > 0 ? static_cast<float>(fs.l2(f) * norm) : -1.0f;  // -1: flipped
  frame.f32("stretch", s);
}

// ---- request parsing ----------------------------------------------------------------------------

json parse_body(const ApiRequest& req, std::size_t limit) {
  if (req.body.size() > limit) throw HttpError(413, "request body too large (" + std::to_string(req.body.size()) + " bytes, limit " + std::to_string(limit) + ")");
  if (req.body.empty()) return json::object();
  json j = json::parse(req.body, nullptr, false);
  if (j.is_discarded()) throw HttpError(400, "malformed JSON body");
  if (!j.is_object()) throw HttpError(400, "JSON body must be an object");
  return j;
}

void allow_keys(const json& j, std::initializer_list<const char*> keys) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::none_of(keys.begin(), keys.end(), [&](const char* k) { return it.key() == k; }))
      throw HttpError(400, "unknown key '" + it.key() + "'");
}

std::string get_string(const json& j, const char* key, const std::string& def, std::initializer_list<const char*> allowed) {
  if (!j.contains(key)) return def;
  if (!j[key].is_string()) throw HttpError(400, std::string(key) + ": must be a string");
  const std::string v = j[key].get<std::string>();
  if (allowed.size() && std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return v == a; })) {
    std::string list;
    for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    throw HttpError(400, std::string(key) + ": '" + v + "' is not one of " + list);
  }
  return v;
}

double get_number(const json& j, const char* key, double def, double lo, double hi) {
  if (!j.contains(key)) return def;
  if (!j[key].is_number()) throw HttpError(400, std::string(key) + ": must be a number");
  const double v = j[key].get<double>();
  if (!(v >= lo && v <= hi)) throw HttpError(400, std::string(key) + ": " + j[key].dump() + " outside [" + io::format_double(lo) + ", " + io::format_double(hi) + "]");
  return v;
}

int get_int(const json& j, const char* key, int def, int lo, int hi) {
  const double v = get_number(j, key, def, lo, hi);
  if (v != std::floor(v)) throw HttpError(400, std::string(key) + ": must be an integer");
  return static_cast<int>(v);
}

std::string random_id() {
  static std::mutex m;
  static std::mt19937_64 rng(std::random_device{}());
  std::lock_guard lock(m);
  char buf[33];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(rng()), static_cast<unsigned long long>(rng()));
  return buf;
}

// ---- session state ------------------------------------------------------------------------------

/// A mesh as uploaded: its name and what the UI shows of it. Each session has its own Project.
struct Model {
  std::string name, format;
  TriMesh mesh;  // as loaded
  json info;
};

std::shared_ptr<const Model> make_model(io::LoadedMesh loaded, const std::string& name, int max_faces) {
  if (loaded.mesh.n_faces() > max_faces)
    throw HttpError(413, name + ": " + std::to_string(loaded.mesh.n_faces()) + " faces, the server takes at most " + std::to_string(max_faces));
  auto m = std::make_shared<Model>();
  m->name = name;
  m->format = loaded.format;
  m->mesh = std::move(loaded.mesh);
  return m;
}

struct JobState {
  int id = 0;
  std::string kind, state = "idle", stage, error;
  double progress = 0;
  json result;
  Clock::time_point start{};
  double elapsed_ms = 0;
  std::shared_ptr<std::atomic<bool>> cancel;
};

}  // namespace

struct Api::Session {
  std::string id;
  std::mutex mutex;  // guards everything below (the project guards its own results)
  Clock::time_point last_used = Clock::now();
  std::shared_ptr<const Model> model;
  std::shared_ptr<Project> project;  // the pipeline: maps, caches, spring preview
  json initial_summary;
  std::optional<MapSlot> assisted;   // the slot the UI calls "assisted": the last assist or preview
  json assisted_summary;
  std::map<std::string, json> remeshes;  // "initial" / "assisted" -> summary (the meshes live in the project)
  RegionSets selection;  // input-face ids, the last one the client sent
  JobState job;
  int next_job = 1;

  void reset_model(std::shared_ptr<const Model> m) {
    auto project_of = std::make_shared<Project>(m->mesh);  // validates and repairs (InvalidInput names the problem)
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
  MapSlot slot_of_which(const std::string& which) const {
    if (which == "initial") return MapSlot::Initial;
    if (!assisted) throw HttpError(409, "run the assisted map first");
    return *assisted;
  }
};

struct Api::Impl {
  ApiOptions options;
  mutable std::mutex mutex;  // guards sessions
  std::map<std::string, std::shared_ptr<Session>> sessions;
  std::shared_ptr<const Model> initial_model;
  std::atomic<int> running{0};
  std::mutex jobs_mutex;
  std::condition_variable jobs_done;
  std::atomic<bool> shutting_down{false};

  explicit Impl(ApiOptions o) : options(std::move(o)) {
    if (!options.initial_mesh.empty()) {
      io::LoadedMesh m = io::load_mesh(options.initial_mesh);
      std::string name = options.initial_mesh;
      if (const auto slash = name.find_last_of('/'); slash != std::string::npos) name = name.substr(slash + 1);
      initial_model = make_model(std::move(m), name, options.max_faces);
      Session probe;  // refuse a mesh the pipeline refuses at start-up, not in every tab
      probe.reset_model(initial_model);
      initial_model = probe.model;
    }
  }

  std::shared_ptr<Session> create_session() {
    std::lock_guard lock(mutex);
    const auto now = Clock::now();
    for (auto it = sessions.begin(); it != sessions.end();) {
      std::unique_lock sl(it->second->mutex, std::try_to_lock);
      const bool idle = sl.owns_lock() && it->second->job.state != "running" &&
                        std::chrono::duration<double>(now - it->second->last_used).count() > options.session_idle_s;
      it = idle ? sessions.erase(it) : std::next(it);
    }
    if (static_cast<int>(sessions.size()) >= options.max_sessions) {
      // Drop the least recently used session without a running job.
      auto victim = sessions.end();
      for (auto it = sessions.begin(); it != sessions.end(); ++it) {
        std::unique_lock sl(it->second->mutex, std::try_to_lock);
        if (!sl.owns_lock() || it->second->job.state == "running") continue;
        if (victim == sessions.end() || it->second->last_used < victim->second->last_used) victim = it;
      }
      if (victim == sessions.end()) throw HttpError(429, "too many sessions with running jobs; try again later");
      sessions.erase(victim);
    }
    auto s = std::make_shared<Session>();
    s->id = random_id();
    if (initial_model) s->reset_model(initial_model);
    sessions[s->id] = s;
    return s;
  }

  std::shared_ptr<Session> find_session(const ApiRequest& req) {
    const auto p = req.params.find("session");
    if (p == req.params.end()) throw HttpError(400, "missing ?session= (POST /api/session makes one)");
    std::lock_guard lock(mutex);
    const auto it = sessions.find(p->second);
    if (it == sessions.end()) throw HttpError(404, "unknown session (it may have expired); reload the page");
    return it->second;
  }

  static void require_model(const Session& s) {
    if (!s.model) throw HttpError(409, "no mesh loaded: upload one or generate a shape first");
  }
  static void require_idle(const Session& s) {
    if (s.job.state == "running") throw HttpError(409, "a " + s.job.kind + " job is running; cancel it or wait");
  }

  static RegionSets parse_selection(const Session& s, const json& sel) {
    RegionSets sets;
    try {
      sets = io::parse_selection_json(dump(sel), "selection");
      s.project->check_regions(sets);
    } catch (const IoError& e) {
      throw HttpError(400, e.what());
    } catch (const InvalidInput& e) {
      throw HttpError(400, e.what());
    }
    return sets;
  }

  json state_json(const Session& s) const {
    json j;
    j["session"] = s.id;
    j["model"] = s.model ? s.model->info : json(nullptr);
    j["initial"] = s.initial_summary;
    j["assisted"] = s.assisted_summary;
    json rm = json::object();
    for (const auto& [k, v] : s.remeshes) rm[k] = v;
    j["remesh"] = rm;
    j["job"] = job_json(s.job);
    j["selection"] = {{"adjust", s.selection.adjust.size()}, {"fixed", s.selection.fixed.size()}};
    return j;
  }

  static json job_json(const JobState& job) {
    json j{{"id", job.id}, {"kind", job.kind}, {"state", job.state}, {"stage", job.stage}, {"progress", job.progress}};
    j["elapsed_ms"] = job.state == "running" ? ms_since(job.start) : job.elapsed_ms;
    if (!job.error.empty()) j["error"] = job.error;
    if (!job.result.is_null()) j["result"] = job.result;
    return j;
  }

  // ---- jobs -------------------------------------------------------------------------------------

  /// Starts `work` on its own thread as the session's job. `work` gets a progress function
  /// (stage, fraction) that throws JobCancelled once the job is cancelled or over its time limit.
  json start_job(const std::shared_ptr<Session>& s, const std::string& kind,
                 std::function<json(const std::function<void(const std::string&, double)>&)> work) {
    require_idle(*s);
    if (running.fetch_add(1) >= options.max_jobs) {
      running.fetch_sub(1);
      throw HttpError(429, "server busy: " + std::to_string(options.max_jobs) + " jobs are running; try again shortly");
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
        if (sp->job.id == id) sp->job.stage = stage, sp->job.progress = std::clamp(fraction, 0.0, 1.0);
      }
    };
    std::thread([this, weak, work = std::move(work), progress, id] {
      std::string state = "done", error;
      json result;
      try {
        result = work(progress);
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
      // Notify under the lock: once it is released the destructor may free this Impl.
      std::lock_guard lock(jobs_mutex);
      running.fetch_sub(1);
      jobs_done.notify_all();
    }).detach();
    return job_json(s->job);
  }

  // Request bodies are the core options' JSON (io::*_options_from_json: defaults, known keys and
  // ranges live there); an option error is the client's (400).
  template <class F>
  static auto options_from(F&& parse) {
    try {
      return parse();
    } catch (const InvalidOption&) {
      throw;  // 400, type "usage"
    } catch (const InvalidInput& e) {
      throw HttpError(400, e.what());
    }
  }

  static json initial_summary(const ParamResult& r, const ParamOptions& po, const Project& project) {
    json j = io::to_json(r, po);
    if (r.was_cut) j["cut"] = {{"cut_edges", r.cut.cut_edges}, {"cut_percent", r.cut.cut_percent}, {"augment_iterations", r.cut.augment_iterations}};
    if (po.domain == Domain::Square) {
      const GridSupport g = uvbrush::grid_support(r.mesh, r.uv);
      j["grid_support"] = io::to_json(g);
      j["grids"] = g.suggested();
    } else {
      j["grids"] = json::array();
    }
    (void)project;
    return j;
  }

  json param_job(const std::shared_ptr<Session>& s, const json& body) {
    ParamOptions po = options_from([&] { return io::param_options_from_json(body); });
    auto project = s->project;
    const std::weak_ptr<Session> weak = s;
    return start_job(s, "param", [project, po, weak](const auto& progress) mutable {
      const auto t0 = Clock::now();
      progress("cut", 0);
      po.cut.on_augment = [&](int step, double) { progress("cut: augmentation step " + std::to_string(step), 0.05 + 0.4 * std::min(1.0, step / 20.0)); };
      po.stretch.on_round = [&](int round, double, bool) { progress("Yoshizawa round " + std::to_string(round), 0.5 + 0.45 * std::min(1.0, round / 30.0)); };
      const auto r = project->map(po);
      json j;
      try {
        progress("spring preview setup", 0.97);
        if (r->metrics.flipped == 0) project->prepare_preview();
        j = initial_summary(*r, po, *project);
      } catch (...) {
        // The project holds the new map already: the session forgets the old map's summaries.
        if (auto sp = weak.lock()) {
          std::lock_guard lock(sp->mutex);
          sp->initial_summary = nullptr;
          sp->assisted.reset();
          sp->assisted_summary = nullptr;
          sp->remeshes.clear();
        }
        throw;
      }
      j["time_ms"] = ms_since(t0);
      if (auto sp = weak.lock()) {
        std::lock_guard lock(sp->mutex);
        if (sp->project != project) throw JobCancelled("the mesh changed while the map was computed");
        sp->initial_summary = j;
        sp->assisted.reset();
        sp->assisted_summary = nullptr;
        sp->remeshes.clear();
      }
      return j;
    });
  }

  static json assist_summary(const AssistResult& r, const ParamResult& initial, const AssistOptions& o) {
    json j = io::to_json(r, initial);  // the CLI's `assist --json` keys
    j["solver"] = o.solver == AssistSolver::Descent ? "descent" : "spring";
    j["strength"] = o.strength;
    j["warnings"] = r.warnings;
    j["options"] = io::to_json(o);
    return j;
  }

  json assist_job(const std::shared_ptr<Session>& s, json body) {
    if (!s->project->initial()) throw HttpError(409, "run the initial map first");
    if (body.contains("selection")) {
      s->selection = parse_selection(*s, body["selection"]);
      body.erase("selection");
    }
    AssistOptions o = options_from([&] { return io::assist_options_from_json(body); });
    const RegionSets sets = s->selection;
    if (sets.adjust.empty() && sets.fixed.empty()) throw HttpError(400, "the selection is empty: paint R_a (or R_f) first");
    auto project = s->project;
    const std::weak_ptr<Session> weak = s;
    return start_job(s, "assist", [project, sets, o, weak](const auto& progress) mutable {
      progress(o.solver == AssistSolver::Descent ? "descent" : "spring", 0);
      const int sweeps = std::max(1, o.descent.max_sweeps);
      o.descent.on_sweep = [&](int pass, double) { progress("descent sweep " + std::to_string(pass), double(pass) / sweeps); };
      const auto initial = project->initial();
      const auto r = project->assist(sets, o);
      json j = assist_summary(*r, *initial, o);
      if (auto sp = weak.lock()) {
        std::lock_guard lock(sp->mutex);
        if (sp->project != project) throw JobCancelled("the mesh changed while this ran");
        sp->assisted = slot_of(o.solver);
        sp->assisted_summary = j;
        sp->remeshes.erase("assisted");
      }
      return j;
    });
  }

  json remesh_job(const std::shared_ptr<Session>& s, const json& body0) {
    json body = body0;
    std::string which = "initial";
    if (body.contains("which")) {
      which = get_string(body, "which", "initial", {"initial", "assisted"});
      body.erase("which");
    }
    const auto initial = s->project->initial();
    if (!initial) throw HttpError(409, "run the initial map first");
    const MapSlot slot = s->slot_of_which(which);
    if (!s->initial_summary.is_object()) throw HttpError(409, "the initial map is not ready yet");
    if (s->initial_summary.value("domain", "square") != "square") throw HttpError(409, "geometry images need a square map");
    RemeshOptions o = options_from([&] { return io::remesh_options_from_json(body); });
    if (o.hausdorff.samples > options.max_samples)
      throw HttpError(400, "samples: " + std::to_string(o.hausdorff.samples) + " is above this server's limit " + std::to_string(options.max_samples));
    if (o.grid > options.max_grid) throw HttpError(400, "grid: " + std::to_string(o.grid) + " is above this server's limit " + std::to_string(options.max_grid));
    const GridSupport support = uvbrush::grid_support(initial->mesh, initial->uv);
    if (support.fit(o.grid) == GridFit::TooCoarse)
      throw HttpError(400, "grid " + std::to_string(o.grid) + " is too coarse for this cut: the smallest size this map supports is " +
                               std::to_string(support.min_grid));
    auto project = s->project;
    const RegionSets sets = s->selection;
    const std::weak_ptr<Session> weak = s;
    return start_job(s, "remesh", [project, sets, slot, which, o, weak](const auto& progress) mutable {
      o.on_progress = progress;
      const auto r = project->remesh(slot, o, sets);
      json j = io::to_json(*r);
      j["which"] = which;
      if (auto sp = weak.lock()) {
        std::lock_guard lock(sp->mutex);
        if (sp->project != project || (which == "assisted" && sp->assisted != slot)) throw JobCancelled("the map changed while this ran");
        sp->remeshes[which] = j;
      }
      return j;
    });
  }

  // The spring re-solve for the current strokes, synchronously (tens of ms on fandisk).
  ApiResponse preview(Session& s, json body) {
    const auto initial = s.project->initial();
    if (!initial) throw HttpError(409, "run the initial map first");
    if (body.contains("selection")) {
      s.selection = parse_selection(s, body["selection"]);
      body.erase("selection");
    }
    allow_keys(body, {"strength"});
    AssistOptions o = options_from([&] { return io::assist_options_from_json(body); });
    o.solver = AssistSolver::Spring;
    const auto r = s.project->preview(s.selection, o.strength);
    s.assisted = MapSlot::Preview;
    s.assisted_summary = assist_summary(*r, *initial, o);
    s.assisted_summary["preview"] = true;
    s.remeshes.erase("assisted");
    Frame frame(json{{"metrics", s.assisted_summary}});
    add_uv_arrays(frame, initial->mesh, r->uv);
    return frame.response();
  }

  ApiResponse export_file(Session& s, const ApiRequest& req) {
    const auto param = [&](const char* k, const std::string& d) {
      const auto it = req.params.find(k);
      return it == req.params.end() ? d : it->second;
    };
    const std::string what = param("what", "obj"), which = param("which", "initial");
    if (which != "initial" && which != "assisted") throw HttpError(400, "which: '" + which + "' is not initial or assisted");
    std::string stem = s.model->name;
    if (const auto dot = stem.find_last_of('.'); dot != std::string::npos) stem = stem.substr(0, dot);
    ApiResponse r;
    r.content_type = "application/octet-stream";
    if (what == "selection") {
      r.content_type = "application/json";
      r.body = io::selection_json(s.selection);
      r.filename = stem + "_selection.json";
      return r;
    }
    if (what == "obj") {
      const auto initial = s.project->initial();
      if (!initial) throw HttpError(409, "run the initial map first");
      const UvMap uv = s.project->uv(s.slot_of_which(which));
      r.content_type = "text/plain";
      r.body = io::obj_text(initial->mesh, &uv);
      r.filename = stem + "_" + which + ".obj";
      return r;
    }
    if (what == "remesh" || what == "gi_png") {
      if (!s.remeshes.count(which)) throw HttpError(409, "compute the " + which + " remesh first");
      const auto rm = s.project->last_remesh(s.slot_of_which(which));
      if (!rm) throw HttpError(409, "compute the " + which + " remesh first");
      const int n = rm->remesh.image.n;
      if (what == "remesh") {
        r.content_type = "text/plain";
        r.body = io::obj_text(rm->remesh.stitched, nullptr);
        r.filename = stem + "_remesh_" + which + "_" + std::to_string(n) + ".obj";
      } else {
        r.content_type = "image/png";
        r.body = io::geometry_image_png(rm->remesh.image);
        r.filename = stem + "_gi_" + which + "_" + std::to_string(n) + ".png";
      }
      return r;
    }
    throw HttpError(400, "what: '" + what + "' is not obj, remesh, gi_png or selection");
  }

  ApiResponse route(const ApiRequest& req) {
    const std::string& p = req.path;
    const bool get = req.method == "GET", post = req.method == "POST";
    if (p == "/api/health" && get) {
      std::lock_guard lock(mutex);
      return json_response({{"ok", true}, {"sessions", sessions.size()}, {"jobs", running.load()},
                            {"rss_bytes", resident_bytes()}, {"peak_rss_bytes", peak_resident_bytes()}});
    }
    if (p == "/api/session" && post) {
      const auto s = create_session();
      std::lock_guard lock(s->mutex);
      return json_response(state_json(*s));
    }
    if (p == "/api/session" && req.method == "DELETE") {
      // A tab that closes gives its memory back (the UI sends this on pagehide).
      std::shared_ptr<Session> gone;
      {
        const auto sp = find_session(req);
        std::lock_guard lock(mutex);
        sessions.erase(sp->id);
        gone = sp;
      }
      {
        std::lock_guard sl(gone->mutex);
        if (gone->job.cancel) gone->job.cancel->store(true);
      }
      gone.reset();
      ::malloc_trim(0);
      return json_response({{"deleted", true}});
    }
    static const char* known[] = {"/api/state", "/api/load", "/api/generate", "/api/geometry", "/api/sharp", "/api/selection",
                                  "/api/jobs/param", "/api/jobs/assist", "/api/jobs/remesh", "/api/job", "/api/job/cancel",
                                  "/api/preview", "/api/uv", "/api/remesh", "/api/export", "/api/grids"};
    if (std::find(std::begin(known), std::end(known), p) == std::end(known)) {
      if (p == "/api/health" || p == "/api/session") throw HttpError(405, req.method + " is not allowed on " + p);
      throw HttpError(404, "no such route: " + p);
    }
    const bool wants_post = p == "/api/load" || p == "/api/generate" || p == "/api/sharp" || p.rfind("/api/jobs/", 0) == 0 ||
                            p == "/api/job/cancel" || p == "/api/preview" || (p == "/api/selection" && post);
    if (wants_post ? !post : !get) throw HttpError(405, req.method + " is not allowed on " + p);
    const auto s = find_session(req);
    std::lock_guard lock(s->mutex);
    s->last_used = Clock::now();

    if (p == "/api/state") return json_response(state_json(*s));
    if (p == "/api/job") return json_response(job_json(s->job));
    if (p == "/api/job/cancel") {
      if (s->job.state == "running" && s->job.cancel) s->job.cancel->store(true);
      return json_response(job_json(s->job));
    }
    if (p == "/api/load") {
      require_idle(*s);
      if (req.body.size() > options.max_upload_bytes)
        throw HttpError(413, "upload too large (" + std::to_string(req.body.size()) + " bytes, limit " + std::to_string(options.max_upload_bytes) + ")");
      const auto it = req.params.find("name");
      std::string name = it == req.params.end() ? "" : it->second;
      if (const auto slash = name.find_last_of("/\\"); slash != std::string::npos) name = name.substr(slash + 1);  // a name, never a path
      if (name.empty() || name.size() > 255) throw HttpError(400, "missing or too long ?name= (the file name gives the format)");
      s->reset_model(make_model(io::load_mesh_bytes(req.body, name), name, options.max_faces));
      return json_response(state_json(*s));
    }
    if (p == "/api/generate") {
      require_idle(*s);
      const json body = parse_body(req, options.max_json_bytes);
      allow_keys(body, {"shape", "n"});
      const std::string shape = get_string(body, "shape", "cube", {"cube", "torus", "sphere", "grid"});
      const int n = get_int(body, "n", 30, shape == "torus" ? 3 : 1, 400);
      io::LoadedMesh m;
      m.format = "generated";
      m.mesh = shape == "cube" ? generate_cube(n) : shape == "torus" ? generate_torus(n) : shape == "grid" ? generate_grid(n) : generate_sphere(n);
      s->reset_model(make_model(std::move(m), shape + "_" + std::to_string(n) + ".obj", options.max_faces));
      return json_response(state_json(*s));
    }
    require_model(*s);
    if (p == "/api/geometry") {
      const auto initial = s->project->initial();  // one snapshot: mesh and ids of the same map
      const TriMesh& d = initial ? initial->mesh : s->project->mesh();
      Frame frame(json{{"name", s->model->name}, {"vertices", d.n_vertices()}, {"faces", d.n_faces()}, {"input_faces", s->model->mesh.n_faces()}});
      frame.f32("positions", positions_f32(d));
      frame.u32("faces", faces_u32(d));
      const std::vector<int> fi = s->project->input_faces_of_map(initial.get());
      frame.i32("face_input", std::vector<std::int32_t>(fi.begin(), fi.end()));
      return frame.response();
    }
    if (p == "/api/grids") {
      const auto initial = s->project->initial();
      if (!initial) throw HttpError(409, "run the initial map first");
      if (!s->initial_summary.is_object()) throw HttpError(409, "the initial map is not ready yet");
      if (s->initial_summary.value("domain", "square") != "square") throw HttpError(409, "geometry images need a square map");
      const GridSupport g = uvbrush::grid_support(initial->mesh, initial->uv);
      json j = io::to_json(g);
      j["max_grid"] = std::min(g.max_grid, options.max_grid);
      j["suggested"] = g.suggested(std::min(1025, options.max_grid));
      if (const auto it = req.params.find("n"); it != req.params.end()) {
        int n = 0;
        std::size_t used = 0;
        try {
          n = std::stoi(it->second, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != it->second.size()) throw HttpError(400, "n: '" + it->second + "' is not an integer");
        if (n < kMinGrid || n > options.max_grid) throw HttpError(400, "n: " + std::to_string(n) + " is outside [2, " + std::to_string(options.max_grid) + "]");
        j["n"] = n;
        j["fit"] = to_string(g.fit(n));
      }
      return json_response(j);
    }
    if (p == "/api/sharp") {
      const json body = parse_body(req, options.max_json_bytes);
      allow_keys(body, {"angle"});
      const double angle = get_number(body, "angle", 30, 0, 180);
      const TriMesh& m = s->project->mesh();
      return json_response({{"adjust", s->project->input_faces_of(faces_at_sharp_edges(m, Connectivity(m.F, m.n_vertices()), angle))}});
    }
    if (p == "/api/selection") {
      if (get) return json_response(json::parse(io::selection_json(s->selection)));
      s->selection = parse_selection(*s, parse_body(req, options.max_json_bytes));
      return json_response(json::parse(io::selection_json(s->selection)));
    }
    if (p == "/api/jobs/param") {
      require_idle(*s);
      return json_response(param_job(s, parse_body(req, options.max_json_bytes)), 202);
    }
    if (p == "/api/jobs/assist") {
      require_idle(*s);
      return json_response(assist_job(s, parse_body(req, options.max_json_bytes)), 202);
    }
    if (p == "/api/jobs/remesh") {
      require_idle(*s);
      return json_response(remesh_job(s, parse_body(req, options.max_json_bytes)), 202);
    }
    if (p == "/api/preview") {
      require_idle(*s);
      return preview(*s, parse_body(req, options.max_json_bytes));
    }
    if (p == "/api/uv") {
      const auto it = req.params.find("which");
      const std::string which = it == req.params.end() ? "initial" : it->second;
      if (which != "initial" && which != "assisted") throw HttpError(400, "which: '" + which + "' is not initial or assisted");
      const auto initial = s->project->initial();
      if (!initial) throw HttpError(409, "run the initial map first");
      const UvMap uv = s->project->uv(s->slot_of_which(which));
      const json summary = which == "assisted" ? s->assisted_summary : s->initial_summary;
      Frame frame(json{{"which", which}, {"metrics", summary}});
      add_uv_arrays(frame, initial->mesh, uv);
      return frame.response();
    }
    if (p == "/api/remesh") {
      const auto it = req.params.find("which");
      const std::string which = it == req.params.end() ? "initial" : it->second;
      const auto summary = s->remeshes.find(which);
      if (summary == s->remeshes.end()) throw HttpError(409, "compute the " + which + " remesh first");
      const auto rm = s->project->last_remesh(s->slot_of_which(which));
      if (!rm) throw HttpError(409, "compute the " + which + " remesh first");
      const TriMesh& m = rm->remesh.stitched;
      Frame frame(json{{"which", which}, {"summary", summary->second}});
      frame.f32("positions", positions_f32(m));
      frame.u32("faces", faces_u32(m));
      return frame.response();
    }
    return export_file(*s, req);  // "/api/export"
  }
};

Api::Api(ApiOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}

Api::~Api() {
  impl_->shutting_down = true;
  {
    std::lock_guard lock(impl_->mutex);
    for (auto& [id, s] : impl_->sessions) {
      std::lock_guard sl(s->mutex);
      if (s->job.cancel) s->job.cancel->store(true);
    }
  }
  std::unique_lock lock(impl_->jobs_mutex);
  impl_->jobs_done.wait(lock, [&] { return impl_->running.load() == 0; });
}

int Api::sessions() const {
  std::lock_guard lock(impl_->mutex);
  return static_cast<int>(impl_->sessions.size());
}

int Api::running_jobs() const { return impl_->running.load(); }

ApiResponse Api::handle(const ApiRequest& req) {
  try {
    return impl_->route(req);
  } catch (const HttpError& e) {
    return error_response(e.status, e.what());
  } catch (const InvalidOption& e) {
    return error_response(400, e.what(), io::error_type(e));
  } catch (const InvalidInput& e) {
    return error_response(422, std::string("invalid input: ") + e.what() + hint_text(e.hint), io::error_type(e));
  } catch (const IoError& e) {
    return error_response(422, e.what(), io::error_type(e));
  } catch (const SolverFailure& e) {
    return error_response(422, std::string("solver failure: ") + e.what() + hint_text(e.hint), io::error_type(e));
  } catch (const JobCancelled& e) {
    return error_response(409, e.what(), "cancelled");
  } catch (const std::bad_alloc& e) {
    return error_response(413, "out of memory: the request needs more memory than the server has", io::error_type(e));
  } catch (const std::exception& e) {
    return error_response(500, std::string("internal error: ") + e.what(), io::error_type(e));
  }
}

namespace {
std::size_t proc_status_kb(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(key);
  while (std::getline(f, line))
    if (line.compare(0, n, key) == 0) return std::stoul(line.substr(n + 1)) * 1024;
  return 0;
}
}  // namespace

std::size_t resident_bytes() { return proc_status_kb("VmRSS"); }
std::size_t peak_resident_bytes() { return proc_status_kb("VmHWM"); }

}  // namespace uvbrush::server
