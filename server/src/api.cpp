// The API's entry points and its sessions: creation (LRU eviction, idle expiry), lookup, the
// preconditions routes check, and the mapping of exceptions to statuses.
#include "uvbrush/server/api.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "api_impl.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"

namespace uvbrush::server {

using namespace detail;

Api::Impl::Impl(ApiOptions o) : options(std::move(o)) {
  if (!options.initial_mesh.empty()) {
    io::LoadedMesh m = io::load_mesh(options.initial_mesh);
    std::string name = options.initial_mesh;
    if (const auto slash = name.find_last_of('/'); slash != std::string::npos)
      name = name.substr(slash + 1);
    initial_model = make_model(std::move(m), name, options.max_faces);
    Session probe;  // refuse a mesh the pipeline refuses at start-up, not in every tab
    probe.reset_model(initial_model);
    initial_model = probe.model;
    initial_project = probe.project;  // a prototype: every tab gets an unmapped copy
  }
}

int Api::Impl::largest_remesh_grid() const {
  // 2 (n - 1)^2 faces within --max-faces, and their job's reservation within the budget's room.
  const double by_faces = 1 + std::floor(std::sqrt(options.max_faces / 2.0));
  const std::size_t kept = budget.resident();
  const double room = static_cast<double>(budget.limit() - std::min(budget.limit(), kept));
  const double by_memory = 1 + std::floor(std::sqrt(room / (2.0 * kRemeshJobBytesPerFace)));
  return static_cast<int>(std::min({by_faces, by_memory, static_cast<double>(options.max_grid)}));
}

MemoryBudget::Hold Api::Impl::reserve(std::size_t bytes, const std::string& what, bool resident, std::size_t replacing) {
  int status = 0;
  std::string why;
  MemoryBudget::Hold h = budget.try_reserve(bytes, what, &status, &why, resident, replacing);
  if (!h.bytes() && bytes) throw HttpError(status, why);
  return h;
}

std::shared_ptr<Api::Session> Api::Impl::create_session() {
  // The new tab's project is made outside the lock: copying a large mesh must not stall others.
  auto s = std::make_shared<Session>();
  s->id = random_id();
  if (initial_model) {
    MemoryBudget::Hold h = reserve(static_cast<std::size_t>(initial_model->mesh.n_faces()) * kSessionBytesPerFace, "a tab with the startup mesh", true);
    s->reset_model(initial_model, initial_project->unmapped_copy());
    s->resident = std::move(h);
  }
  std::lock_guard lock(mutex);
  const auto now = Clock::now();
  for (auto it = sessions.begin(); it != sessions.end();) {
    bool idle = false;
    {
      std::unique_lock sl(it->second->mutex, std::try_to_lock);
      idle = sl.owns_lock() && it->second->job.state != "running" &&
             std::chrono::duration<double>(now - it->second->last_used).count() > options.session_idle_s;
    }  // unlocked before the erase may free the session and its mutex
    it = idle ? sessions.erase(it) : std::next(it);
  }
  if (static_cast<int>(sessions.size()) >= options.max_sessions) {
    // Drop the least recently used session without a running job.
    auto victim = sessions.end();
    for (auto it = sessions.begin(); it != sessions.end(); ++it) {
      std::unique_lock sl(it->second->mutex, std::try_to_lock);
      if (!sl.owns_lock() || it->second->job.state == "running") continue;
      if (victim == sessions.end() || it->second->last_used < victim->second->last_used)
        victim = it;
    }
    if (victim == sessions.end())
      throw HttpError(429, "too many sessions with running jobs; try again later");
    sessions.erase(victim);
  }
  sessions[s->id] = s;
  return s;
}

std::shared_ptr<Api::Session> Api::Impl::find_session(const ApiRequest& req) {
  const auto p = req.params.find("session");
  if (p == req.params.end())
    throw HttpError(400, "missing ?session= (POST /api/session makes one)");
  std::lock_guard lock(mutex);
  const auto it = sessions.find(p->second);
  if (it == sessions.end())
    throw HttpError(404, "unknown session (it may have expired); reload the page");
  return it->second;
}

void Api::Impl::require_model(const Session& s) {
  if (!s.model) throw HttpError(409, "no mesh loaded: upload one or generate a shape first");
}
void Api::Impl::require_idle(const Session& s) {
  if (s.job.state == "running")
    throw HttpError(409, "the " + s.job.kind + " job is still running; cancel it or wait");
}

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
MemoryBudget& Api::memory() { return impl_->budget; }

ApiResponse Api::handle(const ApiRequest& req) {
  try {
    // A JSON body's parse is reserved before it happens (64 MB of "[{},{}...]" would be ~2 GB).
    MemoryBudget::Hold parse;
    if (!req.body.empty() && req.path != "/api/load") parse = impl_->reserve(json_peak_bytes(req.body), "parsing this JSON body");
    return impl_->route(req);
  } catch (const HttpError& e) {
    return error_response(e.status, e.what());
  } catch (const InvalidOption& e) {
    return error_response(400, e.what(), io::error_type(e));
  } catch (const InvalidInput& e) {
    return error_response(422, std::string("invalid input: ") + e.what() + hint_text(e.hint),
                          io::error_type(e));
  } catch (const IoError& e) {
    return error_response(422, e.what(), io::error_type(e));
  } catch (const SolverFailure& e) {
    return error_response(422, std::string("solver failure: ") + e.what() + hint_text(e.hint),
                          io::error_type(e));
  } catch (const JobCancelled& e) {
    return error_response(409, e.what(), "cancelled");
  } catch (const std::bad_alloc& e) {
    return error_response(413, "out of memory: the request needs more memory than the server has",
                          io::error_type(e));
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
