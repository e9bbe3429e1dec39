#pragma once

// Internal: the server's request vocabulary: client errors, JSON responses, body parsing.

#include <chrono>
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "uvbrush/errors.h"
#include "uvbrush/server/api.h"

namespace uvbrush::server::detail {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

/// A request the client got wrong: the status and the message the UI shows.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& m) : std::runtime_error(m), status(s) {}
};

/// Thrown from the pipeline's progress callbacks to stop a job.
struct JobCancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};

double ms_since(Clock::time_point t0);
/// JSON text; invalid UTF-8 in echoed client strings becomes U+FFFD.
std::string dump(const json& j);
ApiResponse json_response(const json& j, int status = 200);
/// {"error": message, "type": ...}: the message for people, the type for programs (the types of
/// io::error_type(), plus "request" for a malformed request and "cancelled").
ApiResponse error_response(int status, const std::string& message,
                           const std::string& type = "request");
/// The server's wording of a core error hint: the web control that helps.
std::string hint_text(Hint h);

/// The JSON object of a body (empty body: {}); 413 over `limit`, 400 when malformed.
json parse_body(const ApiRequest& req, std::size_t limit);
/// 400 naming the first key not in `keys`.
void allow_keys(const json& j, std::initializer_list<const char*> keys);
std::string get_string(const json& j, const char* key, const std::string& def,
                       std::initializer_list<const char*> allowed);
double get_number(const json& j, const char* key, double def, double lo, double hi);
int get_int(const json& j, const char* key, int def, int lo, int hi);
/// 128 random bits as hex (the session id).
std::string random_id();

}  // namespace uvbrush::server::detail
