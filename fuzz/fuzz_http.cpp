// Structured fuzzer of the HTTP layer (server/src/http.cpp and the front door) against a real
// `serve()` on a loopback port: each input picks a method, a route, a set of headers from a
// dictionary of the cases that matter (Host and Origin, foreign and own; Content-Type;
// Content-Encoding; chunked; right, wrong and huge Content-Length; the API token right, wrong or
// missing; Sec-Fetch-Site; a head cut short), and a body, sends it over a raw socket and reads the
// answer. Invariants: the server stays up; no 5xx; a foreign Host never gets 2xx; an API call
// without the token never gets 2xx (but /api/health); a foreign Origin never changes state.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <future>
#include <iostream>
#include <string>
#include <thread>

#include "fuzz_common.h"
#include "uvbrush/server/http.h"

namespace {

int g_port = 0;
std::string g_token;

int connect_loopback() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(g_port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    std::cerr << "fuzz_http: the server does not accept connections\n";
    std::abort();
  }
  return fd;
}

// Sends `request`, returns the status of the answer (0 when the server closed without one).
int exchange(const std::string& request, bool half_close) {
  const int fd = connect_loopback();
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  if (half_close) ::shutdown(fd, SHUT_WR);
  std::string got;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    got.append(buf, static_cast<size_t>(n));
    if (got.size() > (1u << 22)) break;
  }
  ::close(fd);
  if (got.rfind("HTTP/1.1 ", 0) != 0) return 0;
  return std::atoi(got.c_str() + 9);
}

void start_server() {
  static std::once_flag once;
  std::call_once(once, [] {
    std::promise<int> bound;
    auto port = bound.get_future();
    std::thread([p = std::move(bound)]() mutable {
      uvbrush::server::HttpOptions h;
      h.port = 0;
      h.threads = 8;
      h.read_timeout_s = 1;
      h.head_timeout_s = 0.05;
      uvbrush::server::ApiOptions o;
      o.max_faces = 3000;
      o.max_upload_bytes = 1 << 20;
      o.max_json_bytes = 1 << 20;
      o.memory_budget_bytes = std::size_t(256) << 20;
      uvbrush::server::serve(h, o, [&](int port) { p.set_value(port); });
    }).detach();
    g_port = port.get();
    const int fd = connect_loopback();
    const std::string get = "GET / HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(g_port) + "\r\n\r\n";
    ::send(fd, get.data(), get.size(), MSG_NOSIGNAL);
    std::string got;
    char buf[4096];
    for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) got.append(buf, static_cast<size_t>(n));
    ::close(fd);
    const size_t at = got.find("X-Uvbrush-Token: ");
    if (at == std::string::npos) std::abort();
    g_token = got.substr(at + 17, 64);
  });
}

const char* kMethods[] = {"GET", "POST", "PUT", "DELETE", "PATCH", "HEAD", "OPTIONS", "G\x01T"};
const char* kPaths[] = {"/api/health", "/api/session", "/api/state?session=x", "/api/generate?session=x", "/api/load?session=x&name=a.obj",
                        "/", "/index.html", "/api/export?session=x&what=obj", "/../etc/passwd", "/api/jobs/param?session=x", "*", ""};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  start_server();
  if (size < 4) return 0;
  const std::string port = std::to_string(g_port);
  const uint8_t m = data[0], p = data[1], h1 = data[2], h2 = data[3];
  const std::string method = kMethods[m % (sizeof kMethods / sizeof *kMethods)];
  const std::string path = kPaths[p % (sizeof kPaths / sizeof *kPaths)];
  const std::string body = fuzz_bytes(data + 4, size - 4);
  const bool foreign_host = h1 & 1, no_host = h1 & 2, foreign_origin = h1 & 4, own_origin = h1 & 8;
  const int token = (h1 >> 4) & 3;  // 0 none, 1 header, 2 cookie, 3 wrong
  const int length = (h1 >> 6) & 3;  // 0 right, 1 none, 2 short, 3 huge
  std::string req = method + " " + path + " HTTP/1.1\r\n";
  if (!no_host) req += "Host: " + std::string(foreign_host ? "attacker.example" : "127.0.0.1:" + port) + "\r\n";
  if (foreign_origin) req += "Origin: http://attacker.example\r\n";
  else if (own_origin) req += "Origin: http://127.0.0.1:" + port + "\r\n";
  if (token == 1) req += "X-Uvbrush-Token: " + g_token + "\r\n";
  if (token == 2) req += "Cookie: a=b; uvbrush_token_" + port + "=" + g_token + "\r\n";
  if (token == 3) req += "X-Uvbrush-Token: " + std::string(64, 'a') + "\r\n";
  switch (h2 & 7) {
    case 0: req += "Content-Type: application/json\r\n"; break;
    case 1: req += "Content-Type: text/plain\r\n"; break;
    case 2: req += "Content-Type: multipart/form-data; boundary=x\r\n"; break;
    case 3: req += "Content-Type: application/octet-stream\r\n"; break;
    case 4: req += "Content-Type: application/x-www-form-urlencoded\r\n"; break;
    default: break;
  }
  if (h2 & 8) req += "Content-Encoding: gzip\r\n";
  if (h2 & 16) req += "Transfer-Encoding: chunked\r\n";
  if (h2 & 32) req += "Sec-Fetch-Site: cross-site\r\n";
  const bool cut_head = h2 & 64, half_close = h2 & 128;
  if (length == 0) req += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  if (length == 2) req += "Content-Length: " + std::to_string(body.size() + 7) + "\r\n";
  if (length == 3) req += "Content-Length: 99999999999999999999\r\n";
  if (!cut_head) req += "\r\n" + body;
  const int status = exchange(req, half_close || cut_head);
  if (status >= 500) {
    std::cerr << "fuzz_http: " << status << " for\n" << req.substr(0, 600) << "\n";
    std::abort();
  }
  const bool api = path.rfind("/api/", 0) == 0 && path != "/api/health";
  if (status >= 200 && status < 300 && (foreign_host || (api && token != 1 && token != 2) ||
                                        (api && foreign_origin && method != "GET" && method != "HEAD"))) {
    std::cerr << "fuzz_http: served " << status << " to\n" << req.substr(0, 600) << "\n";
    std::abort();
  }
  return 0;
}
