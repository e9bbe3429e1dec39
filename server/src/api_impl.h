#pragma once

// Internal: the API's state (sessions, job slots) and its handlers, defined across sessions and
// routing (api.cpp), jobs (jobs.cpp) and the route table with the synchronous handlers
// (routes.cpp).

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "frames.h"
#include "request.h"
#include "session.h"
#include "uvbrush/io/json.h"

namespace uvbrush::server {

struct Api::Impl {
  ApiOptions options;
  MemoryBudget budget{options.memory_budget_bytes};
  mutable std::mutex mutex;  // guards sessions
  std::map<std::string, std::shared_ptr<Session>> sessions;
  std::shared_ptr<const detail::Model> initial_model;
  std::shared_ptr<const Project> initial_project;  // of initial_model; never mapped
  std::atomic<int> running{0};
  std::mutex jobs_mutex;
  std::condition_variable jobs_done;
  std::atomic<bool> shutting_down{false};

  explicit Impl(ApiOptions o);

  // ---- sessions (api.cpp) ----
  std::shared_ptr<Session> create_session();
  std::shared_ptr<Session> find_session(const ApiRequest& req);
  static void require_model(const Session& s);
  static void require_idle(const Session& s);

  // ---- jobs (jobs.cpp) ----
  /// Starts `work` on its own thread as the session's job. `work` gets a progress function
  /// (stage, fraction) that throws JobCancelled once the job is cancelled or over its time limit.
  /// `hold` is the job's memory reservation, released when it ends (work may take from it what
  /// its result keeps resident).
  detail::json start_job(
      const std::shared_ptr<Session>& s, const std::string& kind, MemoryBudget::Hold hold,
      std::function<detail::json(const std::function<void(const std::string&, double)>&, MemoryBudget::Hold&)> work);
  /// Reserves or throws HttpError 413 / 429.
  MemoryBudget::Hold reserve(std::size_t bytes, const std::string& what, bool resident = false, std::size_t replacing = 0);
  /// The largest remesh size this server can make for a tab now (--max-faces, the budget).
  int largest_remesh_grid() const;
  static detail::json job_json(const detail::JobState& job);
  static detail::json initial_summary(const ParamResult& r, const ParamOptions& po, const Project& project);
  static detail::json assist_summary(const AssistResult& r, const ParamResult& initial,
                                     const AssistOptions& o);
  detail::json param_job(const std::shared_ptr<Session>& s, const detail::json& body);
  detail::json assist_job(const std::shared_ptr<Session>& s, detail::json body);
  detail::json remesh_job(const std::shared_ptr<Session>& s, const detail::json& body);

  // ---- synchronous handlers and the route table (routes.cpp) ----
  static RegionSets parse_selection(const Session& s, const detail::json& sel);
  detail::json state_json(const Session& s) const;
  ApiResponse preview(Session& s, detail::json body);
  ApiResponse export_file(Session& s, const ApiRequest& req);
  ApiResponse route(const ApiRequest& req);

  // Request bodies are the core options' JSON (io::*_options_from_json: defaults, known keys and
  // ranges live there); an option error is the client's (400, type "usage").
  template <class F>
  static auto options_from(F&& parse) {
    try {
      return parse();
    } catch (const InvalidOption&) {
      throw;
    } catch (const InvalidInput& e) {
      throw detail::HttpError(400, e.what());
    }
  }
};

}  // namespace uvbrush::server
