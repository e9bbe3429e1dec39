// Fuzzes the server's request handlers (Api::handle, everything behind the HTTP layer): a route
// and method picked by the first byte, then "query\0body" (query as k=v&k=v). The session has a
// small mesh and a map, so the map-dependent routes run too. Every answer must be a response
// with a status below 500 and, for 4xx, a JSON {"error": ...}; Api::handle must never throw.
// Each input waits for the jobs it starts, so that a leak is the input's own and is reproducible.
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <thread>

#include <nlohmann/json.hpp>

#include "fuzz_common.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/server/api.h"

namespace {

const char* kRoutes[] = {"/api/state", "/api/load", "/api/generate", "/api/geometry", "/api/sharp", "/api/selection",
                         "/api/jobs/param", "/api/jobs/assist", "/api/jobs/remesh", "/api/job", "/api/job/cancel",
                         "/api/preview", "/api/uv", "/api/remesh", "/api/export", "/api/session", "/api/health", "/api/x"};
const char* kMethods[] = {"GET", "POST", "DELETE", "PUT"};

uvbrush::server::Api& api() {
  static uvbrush::server::Api* a = [] {
    uvbrush::server::ApiOptions o;
    o.max_faces = 3000;
    o.max_jobs = 1;
    o.max_upload_bytes = 1 << 20;
    o.job_time_limit_s = 5;
    return new uvbrush::server::Api(o);
  }();
  return *a;
}

std::string& session() {
  static std::string s = [] {
    auto r = api().handle({"POST", "/api/session", {}, ""});
    const std::string id = nlohmann::json::parse(r.body)["session"];
    api().handle({"POST", "/api/load", {{"session", id}, {"name", "c.obj"}}, uvbrush::io::obj_text(uvbrush::generate_cube(4), nullptr)});
    api().handle({"POST", "/api/jobs/param", {{"session", id}}, "{}"});
    while (nlohmann::json::parse(api().handle({"GET", "/api/job", {{"session", id}}, ""}).body)["state"] == "running")
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return id;
  }();
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  uvbrush::server::ApiRequest req;
  req.path = kRoutes[data[0] % (sizeof kRoutes / sizeof *kRoutes)];
  req.method = kMethods[data[1] % 4];
  const std::string rest = fuzz_bytes(data + 2, size - 2);
  const auto zero = rest.find('\0');
  const std::string query = rest.substr(0, zero);
  req.body = zero == std::string::npos ? "" : rest.substr(zero + 1);
  for (std::size_t i = 0; i < query.size();) {
    std::size_t amp = query.find('&', i);
    if (amp == std::string::npos) amp = query.size();
    const std::string kv = query.substr(i, amp - i);
    const auto eq = kv.find('=');
    req.params[kv.substr(0, eq)] = eq == std::string::npos ? "" : kv.substr(eq + 1);
    i = amp + 1;
  }
  if (!(data[1] & 0x80)) req.params["session"] = session();
  if (req.path == "/api/session" && req.method == "DELETE") return 0;  // keep the one session
  const uvbrush::server::ApiResponse r = api().handle(req);
  // A job started by this input finishes within it: libFuzzer's leak check runs per input, and
  // a job still allocating in the background when the next input ends is no leak of that input
  // (CI once reported one). Jobs have a 5 s limit, well under -timeout.
  while (api().running_jobs() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (r.status >= 500) {
    std::cerr << "fuzz_server: " << req.method << " " << req.path << " -> " << r.status << " " << r.body << "\n";
    std::abort();
  }
  if (r.status >= 400) {
    const auto j = nlohmann::json::parse(r.body, nullptr, false);
    if (!j.is_object() || !j.contains("error")) std::abort();
  }
  return 0;
}
