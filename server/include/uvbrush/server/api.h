#pragma once

// The JSON + binary API of `uvbrush serve`, independent of the HTTP library: a request in, a
// response out. A session is a core Project plus job state; request bodies are the core options'
// JSON (io::*_options_from_json) and every route calls the Project, as the CLI does; nothing
// here re-implements a rule, a default or a cache.
// Thread-safe: handle() may be called from any number of threads at once.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "uvbrush/mesh/validate.h"
#include "uvbrush/server/budget.h"

namespace uvbrush::server {

/// One HTTP request as the API sees it.
struct ApiRequest {
  std::string method;                          ///< "GET", "POST", ...
  std::string path;                            ///< e.g. "/api/state" (no query)
  std::map<std::string, std::string> params;   ///< query parameters
  std::string body;
};

/// One response: JSON ({"error": message, "type": error type} for every 4xx/5xx), or bytes with
/// their content type.
struct ApiResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::string filename;  ///< when set, sent as an attachment (downloads)
};

/// Limits and defaults of a server.
struct ApiOptions {
  std::size_t max_upload_bytes = std::size_t(512) << 20;  ///< a mesh upload at most
  std::size_t max_json_bytes = std::size_t(64) << 20;     ///< a JSON body at most
  int max_faces = kDefaultMaxFaces;     ///< faces of an uploaded or generated mesh at most
  int max_sessions = 64;         ///< browser tabs (sessions) kept; the least recently used idle one goes
  long max_samples = 20'000'000;  ///< Metro samples per direction a remesh request may ask for
  int max_grid = 2049;           ///< remesh size n at most (memory: 2049^2 samples, ~5.2 GB with the distances)
  int max_jobs = 2;              ///< jobs running at once over all sessions (429 beyond)
  double job_time_limit_s = 900; ///< a job is cancelled after this long
  double session_idle_s = 3600;  ///< a session unused this long is dropped
  std::string initial_mesh;      ///< mesh named on the command line: every new session starts with it
  std::size_t memory_budget_bytes = 0;  ///< estimated peak memory of everything at once; 0 = half the RAM
};

class Api {
 public:
  explicit Api(ApiOptions options = {});
  ~Api();  ///< cancels every job and waits for them
  Api(const Api&) = delete;
  Api& operator=(const Api&) = delete;

  /// Routes one request. Never throws: bad requests get 4xx with {"error": "..."}.
  ApiResponse handle(const ApiRequest& request);

  /// Sessions alive and jobs running (for /api/health and the load test).
  int sessions() const;
  int running_jobs() const;
  /// The server's memory budget: the HTTP layer reserves request bodies in it.
  MemoryBudget& memory();

  struct Session;  // per browser tab (server/src/session.h)
  struct Impl;     // sessions, jobs and routes (server/src/api_impl.h)

 private:
  std::unique_ptr<Impl> impl_;
};

/// Resident set size of this process in bytes (from /proc/self/statm); 0 if unknown.
std::size_t resident_bytes();
/// Peak resident set size of this process in bytes (VmHWM); 0 if unknown.
std::size_t peak_resident_bytes();

}  // namespace uvbrush::server
