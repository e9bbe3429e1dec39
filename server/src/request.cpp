#include "request.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <cerrno>
#include <cstdio>

#include <sys/random.h>

#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"

namespace uvbrush::server::detail {

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Messages echo what the client sent (names, parameters), which need not be UTF-8: invalid bytes
// become U+FFFD instead of an exception (fuzz_server found this).
std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

ApiResponse json_response(const json& j, int status) {
  ApiResponse r;
  r.status = status;
  r.body = dump(j);
  return r;
}

ApiResponse error_response(int status, const std::string& message, const std::string& type) {
  return json_response({{"error", message}, {"type", type}}, status);
}

std::string hint_text(Hint h) {
  switch (h) {
    case Hint::None:
      return "";
    case Hint::CircleDomain:
      return " (choose the circle domain)";
    case Hint::AllowInsertion:
      return " (allow vertex insertion)";
    case Hint::LargerGrid:
    case Hint::LargerRemeshGrid:
      return " (choose a larger grid)";
    case Hint::AutoLuBackend:
      return " (use the automatic LU backend)";
  }
  return "";
}

json parse_body(const ApiRequest& req, std::size_t limit) {
  if (req.body.size() > limit)
    throw HttpError(413, "request body too large (" + std::to_string(req.body.size()) +
                             " bytes, limit " + std::to_string(limit) + ")");
  if (req.body.empty()) return json::object();
  json j;
  try {
    j = io::parse_json_limited(req.body, "request body");
  } catch (const IoError& e) {
    throw HttpError(400, std::string(e.what()).find("deeper") != std::string::npos ? e.what() : "malformed JSON body");
  }
  if (!j.is_object()) throw HttpError(400, "JSON body must be an object");
  return j;
}

void allow_keys(const json& j, std::initializer_list<const char*> keys) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::none_of(keys.begin(), keys.end(), [&](const char* k) { return it.key() == k; }))
      throw HttpError(400, "unknown key '" + it.key() + "'");
}

std::string get_string(const json& j, const char* key, const std::string& def,
                       std::initializer_list<const char*> allowed) {
  if (!j.contains(key)) return def;
  if (!j[key].is_string()) throw HttpError(400, std::string(key) + ": must be a string");
  const std::string v = j[key].get<std::string>();
  if (allowed.size() &&
      std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return v == a; })) {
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
  if (!(v >= lo && v <= hi))
    throw HttpError(400, std::string(key) + ": " + j[key].dump() + " outside [" +
                             io::format_double(lo) + ", " + io::format_double(hi) + "]");
  return v;
}

int get_int(const json& j, const char* key, int def, int lo, int hi) {
  const double v = get_number(j, key, def, lo, hi);
  if (v != std::floor(v)) throw HttpError(400, std::string(key) + ": must be an integer");
  return static_cast<int>(v);
}

std::string random_id() {
  // The id is a tab's only credential: 128 bits from the OS CSPRNG (getrandom), never a seeded
  // PRNG whose state observed ids would give away.
  unsigned char r[16];
  std::size_t got = 0;
  while (got < sizeof r) {
    const ssize_t n = ::getrandom(r + got, sizeof r - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error("no random bytes from the OS for a session id");
    got += static_cast<std::size_t>(n);
  }
  char buf[33];
  for (int i = 0; i < 16; ++i) std::snprintf(buf + 2 * i, 3, "%02x", r[i]);
  return buf;
}

}  // namespace uvbrush::server::detail
