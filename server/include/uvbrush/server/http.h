#pragma once

#include <functional>
#include <string>

#include "uvbrush/server/api.h"

namespace uvbrush::server {

/// Settings of the HTTP server around Api.
struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                 ///< 0 = any free port
  std::string web_dir;             ///< the built front end (index.html, assets/); empty = none
  int threads = 64;                ///< request threads (each keep-alive connection holds one while open)
  int read_timeout_s = 30;         ///< a client that stops sending mid-request is dropped after this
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
