#include "uvbrush/server/http.h"

#include <httplib.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <malloc.h>
#include <sys/resource.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "uvbrush/errors.h"

#include "front_door.h"
#include "request.h"

namespace uvbrush::server {

bool is_loopback(const std::string& host) {
  // The parsed address, not its spelling ("127.evil.example" is a host name, not 127/8).
  if (host == "localhost") return true;
  in_addr v4{};
  if (::inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (::inet_pton(AF_INET6, host.c_str(), &v6) == 1)
    return IN6_IS_ADDR_LOOPBACK(&v6) || (IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127);
  return false;
}

namespace {

// A download's file name as the Content-Disposition header carries it: the upload's ?name= is
// the user's, so only [A-Za-z0-9._-] survive (no quote, semicolon or filename*= can be injected).
std::string safe_filename(const std::string& name) {
  std::string out;
  for (unsigned char c : name) out += std::isalnum(c) || c == '.' || c == '_' || c == '-' ? static_cast<char>(c) : '_';
  if (out.empty() || out[0] == '.') out.insert(0, "mesh");
  return out;
}

// RFC 5987: the UTF-8 name with everything but unreserved characters percent-encoded, so a
// non-ASCII name survives (filename*=) and nothing can be injected.
std::string percent_encoded(const std::string& name) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : name)
    if (std::isalnum(c) || c == '.' || c == '_' || c == '-' || c == '~') out += static_cast<char>(c);
    else out += '%', out += hex[c >> 4], out += hex[c & 15];
  return out;
}

}  // namespace

namespace {

struct StaticFile {
  std::string content_type, body;
};

std::string mime_of(const std::string& ext) {
  static const std::map<std::string, std::string> m{
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript"}, {".css", "text/css"},     {".json", "application/json"},
      {".svg", "image/svg+xml"},             {".png", "image/png"},      {".ico", "image/x-icon"}, {".wasm", "application/wasm"},
      {".map", "application/json"},          {".txt", "text/plain"}};
  const auto it = m.find(ext);
  return it == m.end() ? "application/octet-stream" : it->second;
}

// Every file under web_dir, keyed by its URL path ("/index.html", "/assets/app.js").
std::map<std::string, StaticFile> read_web_dir(const std::string& dir) {
  namespace fs = std::filesystem;
  std::map<std::string, StaticFile> files;
  if (dir.empty()) return files;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IoError(dir + ": front-end folder does not exist (build it: bash tools/setup.sh demo)");
  for (const auto& e : fs::recursive_directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    const std::string rel = "/" + fs::relative(e.path(), dir).generic_string();
    files[rel] = {mime_of(e.path().extension().string()), s.str()};
  }
  if (!files.count("/index.html")) throw IoError(dir + ": has no index.html");
  return files;
}

const char* kNoFrontEnd =
    "<!doctype html><meta charset=utf-8><title>uvbrush</title><p>The uvbrush API is running, but the web front end was "
    "not built. Build it with <code>bash tools/setup.sh demo</code> (needs Node.js and npm) or pass "
    "<code>--web-dir</code>.</p>";

// cpp-httplib 0.11 serves a connection only from its own accept loop, which gives each one a
// thread from its first byte (slowloris). The front door (front_door.h) accepts instead and hands
// over connections whose head has arrived; httplib's per-connection entry point is private, so
// its address is taken through an explicit instantiation, where access checks do not apply
// ([temp.spec.general]/6). Our class does not override it: the call runs httplib's own.
struct ProcessTag {
  using type = bool (httplib::Server::*)(socket_t);
  friend type process_member(ProcessTag);
};
template <typename Tag, typename Tag::type Member>
struct ExposePrivate {
  friend typename Tag::type process_member(Tag) { return Member; }
};
template struct ExposePrivate<ProcessTag, &httplib::Server::process_and_close_socket>;

class Server : public httplib::Server {
 public:
  // cpp-httplib listens with a backlog of 5: a burst of new connections overflows it and the
  // kernel drops SYNs (1 s retransmits, occasional resets). listen() again raises the backlog.
  void raise_backlog(int n) { ::listen(svr_sock_.load(), n); }
  int listening_socket() const { return svr_sock_.load(); }
  /// Reads, routes and answers the requests of one accepted connection, then closes it.
  void serve_connection(socket_t fd) { (this->*process_member(ProcessTag{}))(fd); }
  void close_listening_socket() {
    const socket_t s = svr_sock_.exchange(INVALID_SOCKET);  // ends the keep-alive loops too
    if (s != INVALID_SOCKET) ::shutdown(s, SHUT_RDWR), ::close(s);
  }
};

// What a page of another site could do to a server on this machine (README "Threat model"):
// DNS rebinding (a foreign Host), cross-origin writes (a foreign Origin or Sec-Fetch-Site), and
// "simple" cross-origin POSTs that skip the CORS preflight (JSON as text/plain). Empty = allowed.
std::string refuse_foreign(const httplib::Request& req, const HttpOptions& http, int port) {
  const std::string p = std::to_string(port);
  std::string host = req.get_header_value("Host");
  for (char& c : host) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (is_loopback(http.host)) {
    // A loopback server answers only to loopback names.
    bool host_ok = false;
    for (const std::string& name : {std::string("127.0.0.1"), std::string("localhost"), std::string("[::1]"), http.host})
      host_ok = host_ok || host == name + ":" + p || (port == 80 && host == name);
    if (!host_ok) return "Host '" + host + "' is not this server (only 127.0.0.1:" + p + " or localhost:" + p + ")";
  } else {
    // One bound for remote use (--allow-remote) answers to IP addresses, its bound name and the
    // names given with --allow-host: any other name may be a rebinding attacker's.
    std::string name = host;
    if (const size_t colon = name.rfind(':'); colon != std::string::npos && name.find(']', colon) == std::string::npos)
      name = name.substr(0, colon);
    if (name.size() > 2 && name.front() == '[' && name.back() == ']') name = name.substr(1, name.size() - 2);
    in_addr v4{};
    in6_addr v6{};
    const bool literal = ::inet_pton(AF_INET, name.c_str(), &v4) == 1 || ::inet_pton(AF_INET6, name.c_str(), &v6) == 1;
    const bool allowed = literal || name == http.host ||
                         std::find(http.allowed_hosts.begin(), http.allowed_hosts.end(), name) != http.allowed_hosts.end();
    if (!allowed) return "Host '" + host + "' is not this server (an IP address, " + http.host + " or an --allow-host name)";
  }
  if (req.method == "GET" || req.method == "HEAD") return "";
  if (req.has_header("Origin") && req.get_header_value("Origin") != "http://" + host &&
      req.get_header_value("Origin") != "http://" + req.get_header_value("Host"))
    return "cross-origin request from '" + req.get_header_value("Origin") + "' refused";
  if (req.has_header("Sec-Fetch-Site")) {
    const std::string site = req.get_header_value("Sec-Fetch-Site");
    if (site != "same-origin" && site != "none") return "cross-site request refused (Sec-Fetch-Site: " + site + ")";
  }
  // Judged from the headers (this runs before the body is read).
  const std::string length = req.get_header_value("Content-Length");
  if (!length.empty() && length != "0" && req.path != "/api/load") {
    std::string type = req.get_header_value("Content-Type");
    for (char& c : type) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (type.rfind("application/json", 0) != 0)
      return "Content-Type must be application/json, got '" + req.get_header_value("Content-Type") + "'";
  }
  return "";
}

// The API token: a per-server secret from the OS CSPRNG that the page receives with index.html,
// as a SameSite=Strict cookie (sent by the browser on this site's own requests and downloads,
// never on another site's) and as a response header (for scripts: `curl -sI URL`). Every API
// call but /api/health must present it, as that cookie or as the X-Uvbrush-Token header.
struct ApiToken {
  std::string value = detail::random_id() + detail::random_id();  // 256 bits
  std::string cookie_name;                                      // per port: two servers on one host
  bool matches(const std::string& presented) const {
    if (presented.size() != value.size()) return false;
    unsigned char diff = 0;  // constant time
    for (std::size_t i = 0; i < value.size(); ++i) diff |= static_cast<unsigned char>(presented[i] ^ value[i]);
    return diff == 0;
  }
  bool presented_by(const httplib::Request& req) const {
    if (req.has_header("X-Uvbrush-Token")) return matches(req.get_header_value("X-Uvbrush-Token"));
    const std::string cookies = req.get_header_value("Cookie");
    for (std::size_t at = 0; at < cookies.size();) {
      std::size_t end = cookies.find(';', at);
      if (end == std::string::npos) end = cookies.size();
      std::string item = cookies.substr(at, end - at);
      item.erase(0, item.find_first_not_of(' '));
      if (item.rfind(cookie_name + "=", 0) == 0 && matches(item.substr(cookie_name.size() + 1))) return true;
      at = end + 1;
    }
    return false;
  }
  void hand_out(httplib::Response& res) const {
    res.set_header("Set-Cookie", cookie_name + "=" + value + "; Path=/; HttpOnly; SameSite=Strict");
    res.set_header("X-Uvbrush-Token", value);
  }
};

// The connection a request thread serves: body_finished() tells the front door its body is in
// (the route handlers and httplib's error handler run only then), which ends the body's deadline.
thread_local std::function<void()>* tl_body_read = nullptr;
void body_finished() {
  if (tl_body_read && *tl_body_read) (*tl_body_read)(), *tl_body_read = nullptr;
}

}  // namespace

void serve(const HttpOptions& http, const ApiOptions& api_options, const std::function<void(int)>& on_listening,
           const std::function<bool()>& stop_requested) {
  // Each request thread would get its own malloc arena, and glibc keeps what an arena freed: 6
  // sequential 2 MB selections on 6 threads left 360 MB resident; 2 arenas, 53 MB.
  ::mallopt(M_ARENA_MAX, 2);
  const std::map<std::string, StaticFile> files = read_web_dir(http.web_dir);
  Api api(api_options);
  Server svr;
  const int threads = std::max(2, http.threads);
  svr.set_payload_max_length(std::max(api_options.max_upload_bytes, api_options.max_json_bytes) + 1024);
  svr.set_read_timeout(http.read_timeout_s, 0);
  svr.set_write_timeout(http.read_timeout_s, 0);
  // One request per connection: every request passes the front door's head check (a kept-alive
  // connection would read its next head in a request thread, slowly if the client is slow).
  svr.set_keep_alive_max_count(1);

  // Refused before the body is read (httplib calls this ahead of reading content): a compressed
  // body would be inflated before any size check, a chunked one read whole before the 413.
  const std::size_t max_body = std::max(api_options.max_upload_bytes, api_options.max_json_bytes) + 1024;
  // A body is reserved in the memory budget from its Content-Length before httplib reads it, and
  // held until its handler returns (the hold is per request thread: pre-routing, reading and
  // handling run on one thread in turn).
  static thread_local MemoryBudget::Hold body_hold;
  svr.set_post_routing_handler([](const httplib::Request&, httplib::Response&) { body_hold.release(); });
  int port = http.port;  // the bound port, known before the first request
  ApiToken token;
  svr.set_pre_routing_handler([max_body, &api, &http, &port, &token](const httplib::Request& req, httplib::Response& res) {
    body_hold.release();
    auto refuse = [&res](int status, const std::string& why) {
      res.status = status;
      res.set_content(nlohmann::json{{"error", why}, {"type", "request"}}.dump(), "application/json");
      return httplib::Server::HandlerResponse::Handled;
    };
    // One Host, one Content-Length, and that a plain decimal number (a request smuggled past a
    // proxy, or a length httplib and the front door would read differently, is refused).
    if (req.get_header_value_count("Host") > 1) return refuse(400, "more than one Host header");
    if (req.get_header_value_count("Content-Length") > 1) return refuse(400, "more than one Content-Length header");
    if (req.has_header("Content-Length")) {
      const std::string len = req.get_header_value("Content-Length");
      if (len.empty() || len.size() > 19 || len.find_first_not_of("0123456789") != std::string::npos)
        return refuse(400, "Content-Length must be a decimal number of bytes, got '" + len + "'");
    }
    // A foreign page's request, or an API call without the token, is refused before its body is
    // read or reserved: it can neither fill the memory budget nor hold a request thread. The
    // page's files take GET and HEAD only, without a body.
    std::string why = refuse_foreign(req, http, port);
    if (why.rfind("Host", 0) == 0) return refuse(421, why);
    if (req.path.rfind("/api/", 0) != 0) {
      if (req.method != "GET" && req.method != "HEAD") return refuse(405, req.method + " is not allowed on the page's files");
      if (req.has_header("Content-Length") && std::strtoull(req.get_header_value("Content-Length").c_str(), nullptr, 10) != 0)
        return refuse(413, "the page's files take no request body");
    } else {
      if (why.empty() && req.path != "/api/health" && !token.presented_by(req))
        why = "missing or wrong API token: open the app at this server's address (its page carries the token), or send the "
              "X-Uvbrush-Token header that GET / returns";
      if (!why.empty()) return refuse(why.rfind("Content-Type", 0) == 0 ? 415 : 403, why);
    }
    const std::string enc = req.get_header_value("Content-Encoding");
    if (!enc.empty() && enc != "identity") return refuse(415, "Content-Encoding '" + enc + "' is not accepted: send the body uncompressed");
    std::string te = req.get_header_value("Transfer-Encoding");
    std::transform(te.begin(), te.end(), te.begin(), [](unsigned char ch) { return std::tolower(ch); });
    if (te.find("chunked") != std::string::npos) return refuse(411, "chunked bodies are not accepted: send a Content-Length");
    if ((req.method == "POST" || req.method == "PUT" || req.method == "PATCH") && !req.has_header("Content-Length"))
      return refuse(411, "a " + req.method + " needs a Content-Length, 0 for no body (curl: -d '')");  // else httplib reads until its read timeout
    std::string type = req.get_header_value("Content-Type");
    for (char& c : type) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (type.rfind("multipart/", 0) == 0)
      return refuse(415, "multipart bodies are not accepted: send the file's bytes as the body (application/octet-stream)");
    if (req.has_header("Content-Length")) {
      const std::string len = req.get_header_value("Content-Length");
      char* end = nullptr;
      const unsigned long long n = std::strtoull(len.c_str(), &end, 10);
      if (len.empty() || *end != '\0' || n > max_body)
        return refuse(413, "request too large: " + len + " bytes (at most " + std::to_string(max_body) + ")");
      int status = 0;
      std::string why;
      // The body, and the API request's copy of it.
      body_hold = api.memory().try_reserve(2 * static_cast<std::size_t>(n), "this request's body", &status, &why);
      if (n > 0 && !body_hold.bytes()) return refuse(status, why);
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  auto to_api = [&api](const httplib::Request& req, httplib::Response& res) {  // admitted in pre-routing
    body_finished();
    ApiRequest a;
    a.method = req.method == "HEAD" ? "GET" : req.method;  // httplib drops the body of a HEAD answer
    a.path = req.path;
    for (const auto& [k, v] : req.params) a.params[k] = v;
    a.body = req.body;
    const ApiResponse r = api.handle(a);
    res.status = r.status;
    if (!r.filename.empty())
      res.set_header("Content-Disposition", "attachment; filename=\"" + safe_filename(r.filename) + "\"; filename*=UTF-8''" +
                                                percent_encoded(r.filename));
    res.set_header("Cache-Control", "no-store");
    res.set_content(r.body, r.content_type.c_str());
  };
  for (const char* route : {R"(/api/.*)"}) {
    svr.Get(route, to_api);
    svr.Post(route, to_api);
    svr.Put(route, to_api);
    svr.Delete(route, to_api);
    svr.Patch(route, to_api);
  }
  svr.Get(R"(/.*)", [&files, &token, &http, &port](const httplib::Request& req, httplib::Response& res) {
    body_finished();
    const std::string path = req.path == "/" ? "/index.html" : req.path;
    if (path == "/index.html") {
      // The token goes only to a page of this server's own name (not to a rebound one).
      if (const std::string why = refuse_foreign(req, http, port); !why.empty()) {
        res.status = 421;
        return res.set_content(why, "text/plain");
      }
      token.hand_out(res);
      res.set_header("Cache-Control", "no-store");
    }
    const auto it = files.find(path);
    if (it == files.end()) {
      if (files.empty() && path == "/index.html") return res.set_content(kNoFrontEnd, "text/html; charset=utf-8");
      res.status = 404;
      return res.set_content("not found", "text/plain");
    }
    if (path.rfind("/assets/", 0) == 0) res.set_header("Cache-Control", "max-age=31536000, immutable");
    res.set_content(it->second.body, it->second.content_type.c_str());
  });
  // httplib's own 4xx/5xx (payload too large, bad request line) as JSON the UI can show.
  svr.set_error_handler(httplib::Server::HandlerWithResponse([max_body](const httplib::Request& req, httplib::Response& res) {
    body_finished();
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    const bool form = req.get_header_value("Content-Type").rfind("application/x-www-form-urlencoded", 0) == 0;
    const std::string msg = res.status == 413   ? form ? "request too large (form-encoded bodies stop at 8 KiB: send application/json or application/octet-stream)"
                                                       : "request too large (at most " + std::to_string(max_body) + " bytes)"
                            : res.status == 404 ? "not found"
                            : res.status == 400 ? "malformed HTTP request"
                                                : "HTTP error " + std::to_string(res.status);
    res.set_content(nlohmann::json{{"error", msg}}.dump(), "application/json");
    return httplib::Server::HandlerResponse::Handled;
  }));
  svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string msg = "internal error";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      msg += std::string(": ") + e.what();
    } catch (...) {
    }
    res.status = 500;
    res.set_content(nlohmann::json{{"error", msg}}.dump(), "application/json");
  });

  if (port == 0) {
    port = svr.bind_to_any_port(http.host);
    if (port < 0) throw IoError("cannot bind " + http.host + " to any port");
  } else if (!svr.bind_to_port(http.host, port)) {
    throw IoError("cannot listen on " + http.host + ":" + std::to_string(port) + " (in use, or not an address of this machine)");
  }
  token.cookie_name = "uvbrush_token_" + std::to_string(port);
  svr.raise_backlog(SOMAXCONN);
  {  // the front door holds up to max_pending sockets: as many descriptors as the hard limit allows
    rlimit nofile{};
    if (::getrlimit(RLIMIT_NOFILE, &nofile) == 0 && nofile.rlim_cur < nofile.rlim_max) {
      nofile.rlim_cur = nofile.rlim_max;
      ::setrlimit(RLIMIT_NOFILE, &nofile);
    }
  }
  detail::FrontDoorOptions door;
  door.head_timeout_s = http.head_timeout_s;
  door.socket_timeout_s = http.read_timeout_s;
  door.max_per_client = http.max_connections_per_client;
  door.cap_loopback = http.cap_loopback_clients;
  door.min_body_rate = http.min_body_rate;
  door.max_large_bodies = std::max(2, threads / 4);
  // glibc keeps freed memory in its arenas (uvbrush tunes it to, for the factorisations), so the
  // RSS of a server that parsed large bodies stays far above what it holds: give it back.
  // Only while no job runs: a factorisation wants its freed work arrays kept (process_tuning.h).
  door.every_second = [&api] {
    if (api.running_jobs() == 0) ::malloc_trim(0);
  };
  httplib::ThreadPool pool(static_cast<std::size_t>(threads));
  struct Shutdown {  // on every way out: no request thread outlives the server
    Server& svr;
    httplib::ThreadPool& pool;
    ~Shutdown() {
      svr.close_listening_socket();
      pool.shutdown();
    }
  } shutdown{svr, pool};
  if (on_listening) on_listening(port);
  detail::run_front_door(
      svr.listening_socket(), door,
      [&svr, &pool](detail::Connection c) {
        pool.enqueue([&svr, c = std::move(c)]() mutable {
          tl_body_read = &c.body_read;
          svr.serve_connection(c.fd);  // closes c.fd
          tl_body_read = nullptr;
          c.finished();
        });
      },
      [&stop_requested] { return stop_requested && stop_requested(); });

}

}  // namespace uvbrush::server
