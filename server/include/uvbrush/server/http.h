#pragma once

#include <functional>
#include <string>
#include <vector>

#include "uvbrush/server/api.h"

namespace uvbrush::server {

/// Settings of the HTTP server around Api.
struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                 ///< 0 = any free port
  std::string web_dir;             ///< the built front end (index.html, assets/); empty = none
  int threads = 64;                ///< request threads; a connection gets one once its request head is in
  int read_timeout_s = 30;         ///< a client that stops sending mid-body is dropped after this
  double head_timeout_s = 10;      ///< a request head (and a body up to 64 KiB) must arrive within this (408)
  int max_connections_per_client = 128;  ///< per remote address at once (429 beyond)
  bool cap_loopback_clients = false;     ///< apply that cap to loopback addresses too (the browser shares them)
  double min_body_rate = 64 << 10;       ///< bytes/s a body over 64 KiB must keep up (after head_timeout_s); else dropped
  std::vector<std::string> allowed_hosts;  ///< with a non-loopback host: names the Host header may carry (besides IPs and host)
};

/// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback(const std::string& host);

/// Serves the API under /api/ and the front end's files (read into memory at start; only those
/// files are served, so no path reaches the file system). Blocks until stop_requested() returns
/// true (polled) or the process ends. `on_listening(port)` is called once bound.
/// Throws IoError when the port cannot be bound or web_dir is unreadable.
void serve(const HttpOptions& http, const ApiOptions& api, const std::function<void(int)>& on_listening,
           const std::function<bool()>& stop_requested = {});

}  // namespace uvbrush::server
