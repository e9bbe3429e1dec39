#pragma once

// Internal: the server's accept loop. cpp-httplib gives every connection a thread from its
// first byte, so 70 clients sending one header line every 5 s held all 64 request threads
// (slowloris). The front door holds each new connection on one epoll thread, without a thread of
// its own, until its request head (and a small body) is complete, then hands the socket to a
// request thread; connections that are too slow, too large or too many are answered and closed.
// A larger body is read by the request thread against a deadline (a minimum rate) that the front
// door enforces, and only so many are read at once.

#include <cstddef>
#include <functional>

namespace uvbrush::server::detail {

struct FrontDoorOptions {
  double head_timeout_s = 10;               ///< the request head (and a small body) must arrive within this
  std::size_t max_head_bytes = 64 << 10;    ///< a longer head gets 431
  std::size_t small_body_bytes = 64 << 10;  ///< a body this small is awaited too (JSON requests)
  double min_body_rate = 64 << 10;          ///< bytes/s a larger body must keep up, after head_timeout_s of grace
  int max_large_bodies = 16;                ///< larger bodies read at once (429 beyond)
  int max_pending = 4096;                   ///< connections awaiting their head; the oldest goes beyond
  int max_per_client = 128;                 ///< connections at once per remote address
  bool cap_loopback = false;                ///< loopback addresses too (else exempt: the user's browser is one)
  int socket_timeout_s = 30;                ///< SO_RCVTIMEO / SO_SNDTIMEO of handed-over sockets
  std::function<void()> every_second = {};  ///< called on the front door's thread about once a second
};

/// What a request thread gets with a connection: its own descriptor of the socket (a dup: the
/// front door keeps the original until `finished`, so the number is not reused meanwhile),
/// `body_read()` to call once the request's body is in (ends its deadline), and `finished()` to
/// call after it has closed its descriptor.
struct Connection {
  int fd = -1;
  std::function<void()> body_read, finished;
};

/// Accepts on `listen_fd` until `stop()` returns true (polled at least every 100 ms) and gives
/// each connection whose head has arrived to `dispatch`. Throws std::runtime_error when epoll fails.
void run_front_door(int listen_fd, const FrontDoorOptions& options, const std::function<void(Connection)>& dispatch,
                    const std::function<bool()>& stop);

}  // namespace uvbrush::server::detail
