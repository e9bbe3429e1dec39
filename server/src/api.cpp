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

ApiResponse error_response(int status, const std::string& message) { return json_response({{"error", message}}, status); }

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

/// A mesh as uploaded and prepared; shared read-only between sessions started from the CLI's mesh.
struct Model {
  std::string name;
  io::LoadedMesh loaded;
  RepairResult prepared;
  json info;
};

std::shared_ptr<const Model> make_model(io::LoadedMesh loaded, const std::string& name, int max_faces) {
  if (loaded.mesh.n_faces() > max_faces)
    throw HttpError(413, name + ": " + std::to_string(loaded.mesh.n_faces()) + " faces, the server takes at most " + std::to_string(max_faces));
  auto m = std::make_shared<Model>();
  m->name = name;
  m->loaded = std::move(loaded);
  m->prepared = prepare_mesh(m->loaded.mesh);  // throws InvalidInput naming the problem
  m->info = io::to_json(m->prepared.mesh, m->prepared.report);
  m->info["name"] = name;
  m->info["format"] = m->loaded.format;
  m->info["repairs"] = m->prepared.repairs;
  m->info["input_faces"] = m->loaded.mesh.n_faces();
  return m;
}

/// The spring re-solve kept alive between strokes (the live preview).
struct SpringPreview {
  Connectivity conn;
  SpringReparameterizer spring;
  SpringPreview(const ParamResult& p)
      : conn(p.disk.mesh.F, p.disk.mesh.n_vertices()),
        spring(p.disk.mesh, conn, p.disk.loop, p.weights, p.disk_uv, preview_options()) {}
  // One re-solve per stroke: the first step of eq. 3.6 gives most of the density (fandisk creases:
  // 2.35 of the converged 2.68) at a third of the cost; "Run assisted map" with the spring
  // solver iterates to convergence.
  static SpringOptions preview_options() {
    SpringOptions o;
    o.max_iterations = 1;
    return o;
  }
};

struct Assisted {
  AssistResult result;
  std::string solver;
  json summary;
};

struct Remeshed {
  RemeshResult remesh;
  json summary;
};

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
  std::mutex mutex;  // guards everything below
  Clock::time_point last_used = Clock::now();
  std::shared_ptr<const Model> model;
  std::shared_ptr<const ParamResult> initial;
  json initial_summary;
  std::shared_ptr<const CutResult> cut;  // reused by the next map of the same model
  std::shared_ptr<SpringPreview> preview;
  std::shared_ptr<const Assisted> assisted;
  std::map<std::string, std::shared_ptr<const Remeshed>> remeshes;  // "initial" / "assisted"
  RegionSets selection;  // input-face ids, the last one the client sent
  JobState job;
  int next_job = 1;

  void reset_model(std::shared_ptr<const Model> m) {
    model = std::move(m);
    initial.reset();
    initial_summary = nullptr;
    cut.reset();
    preview.reset();
    assisted.reset();
    remeshes.clear();
    selection = {};
  }
  const TriMesh& display_mesh() const { return initial ? initial->mesh : model->prepared.mesh; }
  /// Input-as-loaded face id of each display face.
  std::vector<std::int32_t> face_input() const {
    const TriMesh& d = display_mesh();
    std::vector<std::int32_t> out(static_cast<std::size_t>(d.n_faces()));
    for (int f = 0; f < d.n_faces(); ++f) {
      const int prepared = initial ? initial->face_parent[f] : f;
      out[static_cast<std::size_t>(f)] = model->prepared.kept_faces[prepared];
    }
    return out;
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

  // Labels per display face from input-face ids.
  static std::vector<Region> display_labels(const Session& s, const RegionSets& sets) {
    const int n_input = s.model->loaded.mesh.n_faces();
    std::vector<signed char> input_label(static_cast<std::size_t>(n_input), -1);
    for (int f : sets.adjust) input_label[static_cast<std::size_t>(f)] = 0;
    for (int f : sets.fixed) input_label[static_cast<std::size_t>(f)] = 1;  // both: fixed
    const std::vector<std::int32_t> fi = s.face_input();
    std::vector<Region> labels(fi.size(), Region::None);
    for (std::size_t f = 0; f < fi.size(); ++f) labels[f] = static_cast<Region>(input_label[static_cast<std::size_t>(fi[f])]);
    return labels;
  }

  static RegionSets parse_selection(const Session& s, const json& sel) {
    RegionSets sets;
    try {
      sets = io::parse_selection_json(dump(sel), "selection");
    } catch (const IoError& e) {
      throw HttpError(400, e.what());
    } catch (const InvalidInput& e) {
      throw HttpError(400, e.what());
    }
    const int n = s.model->loaded.mesh.n_faces();
    for (const auto* list : {&sets.adjust, &sets.fixed})
      for (int f : *list)
        if (f < 0 || f >= n)
          throw HttpError(400, "selection: face id " + std::to_string(f) + " out of range [0, " + std::to_string(n) + ")");
    return sets;
  }

  json state_json(const Session& s) const {
    json j;
    j["session"] = s.id;
    j["model"] = s.model ? s.model->info : json(nullptr);
    j["initial"] = s.initial_summary;
    j["assisted"] = s.assisted ? s.assisted->summary : json(nullptr);
    json rm = json::object();
    for (const auto& [k, v] : s.remeshes) rm[k] = v->summary;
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
        state = "failed", error = std::string("invalid input: ") + e.what();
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

  json param_job(const std::shared_ptr<Session>& s, const json& body) {
    allow_keys(body, {"domain", "method", "grid"});
    ParamOptions po;
    po.domain = parse_domain(get_string(body, "domain", "square", {"square", "circle"}));
    po.method = parse_method(get_string(body, "method", "yoshizawa", {"yoshizawa", "floater", "meanvalue", "tutte"}));
    po.grid = get_int(body, "grid", 65, 2, 4097);
    auto model = s->model;
    auto cut = s->cut;
    const std::weak_ptr<Session> weak = s;
    return start_job(s, "param", [model, cut, po, weak](const auto& progress) mutable {
      const auto t0 = Clock::now();
      progress("cut", 0);
      po.cut.on_augment = [&](int step, double) { progress("cut: augmentation step " + std::to_string(step), 0.05 + 0.4 * std::min(1.0, step / 20.0)); };
      po.stretch.on_round = [&](int round, double, bool) { progress("Yoshizawa round " + std::to_string(round), 0.5 + 0.45 * std::min(1.0, round / 30.0)); };
      const TriMesh& mesh = model->prepared.mesh;
      const Connectivity conn(mesh.F, mesh.n_vertices());
      const bool disk = conn.n_components() == 1 && conn.n_boundary_loops() == 1 && conn.euler_characteristic() == 1;
      std::shared_ptr<const CutResult> c = cut;
      std::shared_ptr<CutResult> fresh;
      if (!disk && !c) c = fresh = std::make_shared<CutResult>(cut_to_disk(mesh, conn, po.cut));
      progress("boundary", 0.5);
      auto r = std::make_shared<const ParamResult>(parameterize(mesh, po, c.get()));
      // The map has used the cut's factorisation: the session keeps the cut, not its solver memory.
      if (fresh) fresh->prepared.reset();
      progress("spring preview setup", 0.97);
      auto preview = r->metrics.flipped == 0 ? std::make_shared<SpringPreview>(*r) : nullptr;
      json j = io::to_json(r->metrics);
      j["domain"] = to_string(po.domain);
      j["method"] = to_string(po.method);
      j["grid"] = po.grid;
      j["grid_intervals"] = r->grid_intervals;
      j["was_cut"] = r->was_cut;
      j["inserted_vertices"] = r->inserted_vertices;
      if (r->was_cut) j["cut"] = {{"cut_edges", r->cut.cut_edges}, {"cut_percent", r->cut.cut_percent}, {"augment_iterations", r->cut.augment_iterations}};
      j["time_ms"] = ms_since(t0);
      if (auto sp = weak.lock()) {
        std::lock_guard lock(sp->mutex);
        if (sp->model != model) throw JobCancelled("the mesh changed while the map was computed");
        sp->initial = r;
        sp->initial_summary = j;
        sp->cut = c;
        sp->preview = preview;
        sp->assisted.reset();
        sp->remeshes.clear();
      }
      return j;
    });
  }

  static json assist_summary(const AssistResult& r, const ParamResult& initial, const std::string& solver, double strength) {
    json j = io::to_json(r, initial);  // the CLI's `assist --json` keys
    j["solver"] = solver;
    j["strength"] = strength;
    j["warnings"] = r.warnings;
    return j;
  }

  json assist_job(const std::shared_ptr<Session>& s, const json& body) {
    allow_keys(body, {"solver", "strength", "sweeps", "direction", "seed", "selection"});
    if (!s->initial) throw HttpError(409, "run the initial map first");
    AssistOptions o;
    const std::string solver = get_string(body, "solver", "descent", {"descent", "spring"});
    o.solver = parse_assist_solver(solver);
    o.strength = get_number(body, "strength", 1.0, 1e-6, 1e6);
    o.descent.max_sweeps = get_int(body, "sweeps", 20, 0, 100000);
    o.descent.gradient_direction = get_string(body, "direction", "gradient", {"gradient", "random"}) == "gradient";
    o.descent.seed = static_cast<std::uint64_t>(get_number(body, "seed", 1, 0, 9e15));
    if (body.contains("selection")) s->selection = parse_selection(*s, body["selection"]);
    const std::vector<Region> labels = display_labels(*s, s->selection);
    if (std::none_of(labels.begin(), labels.end(), [](Region r) { return r != Region::None; }))
      throw HttpError(400, "the selection is empty: paint R_a (or R_f) first");
    auto initial = s->initial;
    const int n_input_vertices = s->model->prepared.mesh.n_vertices();
    const std::weak_ptr<Session> weak = s;
    return start_job(s, "assist", [initial, labels, o, solver, n_input_vertices, weak](const auto& progress) mutable {
      progress(solver == "descent" ? "descent" : "spring", 0);
      const int sweeps = std::max(1, o.descent.max_sweeps);
      o.descent.on_sweep = [&](int pass, double) { progress("descent sweep " + std::to_string(pass), double(pass) / sweeps); };
      auto a = std::make_shared<Assisted>();
      a->result = assist(*initial, labels, n_input_vertices, o);
      a->solver = solver;
      a->summary = assist_summary(a->result, *initial, solver, o.strength);
      if (auto sp = weak.lock()) {
        std::lock_guard lock(sp->mutex);
        if (sp->initial != initial) throw JobCancelled("the initial map changed while this ran");
        sp->assisted = a;
        sp->remeshes.erase("assisted");
      }
      return a->summary;
    });
  }

  json remesh_job(const std::shared_ptr<Session>& s, const json& body) {
    allow_keys(body, {"which", "grid"});
    const std::string which = get_string(body, "which", "initial", {"initial", "assisted"});
    if (!s->initial) throw HttpError(409, "run the initial map first");
    if (which == "assisted" && !s->assisted) throw HttpError(409, "run the assisted map first");
    if (s->initial_summary.value("domain", "square") != "square") throw HttpError(409, "geometry images need a square map");
    const int grid = get_int(body, "grid", s->initial_summary.value("grid", 65), 2, 2049);
    const int G = s->initial->grid_intervals;
    if (G > 0 && (grid - 1) % G != 0)
      throw HttpError(400, "grid " + std::to_string(grid) + " does not fit the map's boundary quantum " + std::to_string(G) +
                               " (n - 1 must be a multiple of it); re-run the map with grid " + std::to_string(grid));
    auto initial = s->initial;
    auto assisted = s->assisted;
    auto model = s->model;
    const std::vector<Region> labels = display_labels(*s, s->selection);
    const std::weak_ptr<Session> weak = s;
    return start_job(s, "remesh", [initial, assisted, model, labels, which, grid, weak](const auto& progress) {
      const auto t0 = Clock::now();
      progress("sampling", 0.05);
      const UvMap& uv = which == "assisted" ? assisted->result.uv : initial->uv;
      auto r = std::make_shared<Remeshed>();
      r->remesh = remesh_geometry_image(initial->mesh, uv, grid);
      const MeshReport rep = validate(r->remesh.stitched);
      progress("Hausdorff distance", 0.3);
      const TriMesh& input = model->prepared.mesh;
      const HausdorffResult h = hausdorff(input, r->remesh.stitched);
      json j{{"which", which}, {"grid", grid}, {"vertices", r->remesh.stitched.n_vertices()}, {"faces", r->remesh.stitched.n_faces()},
             {"manifold", rep.manifold}, {"genus", rep.genus ? json(*rep.genus) : json(nullptr)},
             {"boundary_loops", rep.boundary_loops ? json(*rep.boundary_loops) : json(nullptr)}, {"hausdorff", io::to_json(h)}};
      std::vector<int> adjust;
      for (int f = 0; f < initial->mesh.n_faces(); ++f)
        if (labels[static_cast<std::size_t>(f)] == Region::Adjust && initial->face_parent[f] == f) adjust.push_back(f);
      if (!adjust.empty()) {
        progress("Hausdorff distance on R_a", 0.7);
        HausdorffOptions ho;
        ho.faces_a = adjust;
        const HausdorffResult hr = hausdorff(input, r->remesh.stitched, ho);
        j["hausdorff_adjust"] = {{"max", hr.a_to_b.max}, {"mean", hr.a_to_b.mean}, {"rms", hr.a_to_b.rms}};
      }
      j["time_ms"] = ms_since(t0);
      r->summary = j;
      if (auto sp = weak.lock()) {
        std::lock_guard lock(sp->mutex);
        if (sp->initial != initial) throw JobCancelled("the map changed while this ran");
        sp->remeshes[which] = r;
      }
      return j;
    });
  }

  // The spring re-solve for the current strokes, synchronously (tens of ms on fandisk).
  ApiResponse preview(Session& s, const json& body) {
    allow_keys(body, {"strength", "selection"});
    if (!s.initial || !s.preview) throw HttpError(409, "run the initial map first");
    const double strength = get_number(body, "strength", 1.0, 1e-6, 1e6);
    if (body.contains("selection")) s.selection = parse_selection(s, body["selection"]);
    const auto t0 = Clock::now();
    const std::vector<Region> labels = display_labels(s, s.selection);
    const TriMesh& mesh = s.initial->mesh;
    const Connectivity conn(mesh.F, mesh.n_vertices());
    const Eigen::VectorXd w = face_weights(mesh, conn, labels, strength, s.model->prepared.mesh.n_vertices());
    AssistResult r;
    r.uv.uv = s.preview->spring.run(w);
    r.uv.F_uv = s.initial->uv.F_uv;
    r.iterations = s.preview->spring.last_iterations();
    r.metrics = uv_metrics(mesh, r.uv);
    r.adjust = region_report(mesh, r.uv.F_uv, s.initial->uv.uv, r.uv.uv, labels, Region::Adjust);
    r.fixed = region_report(mesh, r.uv.F_uv, s.initial->uv.uv, r.uv.uv, labels, Region::Fixed);
    if (!s.selection.fixed.empty()) r.warnings.push_back("the spring solver cannot keep R_f fixed; the fixed faces are treated as unselected");
    r.time_ms = ms_since(t0);
    auto a = std::make_shared<Assisted>();
    a->solver = "spring";
    a->summary = assist_summary(r, *s.initial, "spring", strength);
    a->summary["preview"] = true;
    a->result = std::move(r);
    s.assisted = a;
    s.remeshes.erase("assisted");
    Frame frame(json{{"metrics", a->summary}});
    add_uv_arrays(frame, mesh, a->result.uv);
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
      if (!s.initial) throw HttpError(409, "run the initial map first");
      if (which == "assisted" && !s.assisted) throw HttpError(409, "run the assisted map first");
      const UvMap& uv = which == "assisted" ? s.assisted->result.uv : s.initial->uv;
      r.content_type = "text/plain";
      r.body = io::obj_text(s.initial->mesh, &uv);
      r.filename = stem + "_" + which + ".obj";
      return r;
    }
    if (what == "remesh" || what == "gi_png") {
      const auto it = s.remeshes.find(which);
      if (it == s.remeshes.end()) throw HttpError(409, "compute the " + which + " remesh first");
      const int n = it->second->remesh.image.n;
      if (what == "remesh") {
        r.content_type = "text/plain";
        r.body = io::obj_text(it->second->remesh.stitched, nullptr);
        r.filename = stem + "_remesh_" + which + "_" + std::to_string(n) + ".obj";
      } else {
        r.content_type = "image/png";
        r.body = io::geometry_image_png(it->second->remesh.image);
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
                                  "/api/preview", "/api/uv", "/api/remesh", "/api/export"};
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
      const TriMesh& d = s->display_mesh();
      Frame frame(json{{"name", s->model->name}, {"vertices", d.n_vertices()}, {"faces", d.n_faces()}, {"input_faces", s->model->loaded.mesh.n_faces()}});
      frame.f32("positions", positions_f32(d));
      frame.u32("faces", faces_u32(d));
      frame.i32("face_input", s->face_input());
      return frame.response();
    }
    if (p == "/api/sharp") {
      const json body = parse_body(req, options.max_json_bytes);
      allow_keys(body, {"angle"});
      const double angle = get_number(body, "angle", 30, 0, 180);
      const TriMesh& m = s->model->prepared.mesh;
      const std::vector<int> faces = faces_at_sharp_edges(m, Connectivity(m.F, m.n_vertices()), angle);
      std::vector<int> input;
      input.reserve(faces.size());
      for (int f : faces) input.push_back(s->model->prepared.kept_faces[f]);
      return json_response({{"adjust", input}});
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
      if (!s->initial) throw HttpError(409, "run the initial map first");
      if (which == "assisted" && !s->assisted) throw HttpError(409, "run the assisted map first");
      const json summary = which == "assisted" ? s->assisted->summary : s->initial_summary;
      Frame frame(json{{"which", which}, {"metrics", summary}});
      add_uv_arrays(frame, s->initial->mesh, which == "assisted" ? s->assisted->result.uv : s->initial->uv);
      return frame.response();
    }
    if (p == "/api/remesh") {
      const auto it = req.params.find("which");
      const std::string which = it == req.params.end() ? "initial" : it->second;
      const auto rm = s->remeshes.find(which);
      if (rm == s->remeshes.end()) throw HttpError(409, "compute the " + which + " remesh first");
      const TriMesh& m = rm->second->remesh.stitched;
      Frame frame(json{{"which", which}, {"summary", rm->second->summary}});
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
  } catch (const InvalidInput& e) {
    return error_response(422, std::string("invalid input: ") + e.what());
  } catch (const IoError& e) {
    return error_response(422, e.what());
  } catch (const SolverFailure& e) {
    return error_response(422, std::string("solver failure: ") + e.what());
  } catch (const JobCancelled& e) {
    return error_response(409, e.what());
  } catch (const std::bad_alloc&) {
    return error_response(413, "out of memory: the request needs more memory than the server has");
  } catch (const std::exception& e) {
    return error_response(500, std::string("internal error: ") + e.what());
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
