#pragma once

// Internal: the server's accept loop. cpp-httplib gives every connection a thread from its
// first byte, so 70 clients sending one header line every 5 s held all 64 request threads
// (slowloris). The front door holds each new connection on one epoll thread, without a thread of
// its own, until its request head (and a small body) is complete, then hands the socket to a
// request thread; connections that are too slow, too large or too many are answered and closed.

#include <cstddef>
#include <functional>

namespace uvbrush::server::detail {

struct FrontDoorOptions {
  double head_timeout_s = 10;             ///< the request head (and a small body) must arrive within this
  std::size_t max_head_bytes = 64 << 10;  ///< a longer head gets 431
  std::size_t small_body_bytes = 64 << 10;  ///< a body this small is awaited too (JSON requests)
  int max_pending = 4096;                 ///< connections awaiting their head; the oldest goes beyond
  int max_per_client = 128;               ///< connections at once per remote address
  bool cap_loopback = false;              ///< loopback addresses too (else exempt: the user's browser is one)
  int socket_timeout_s = 30;              ///< SO_RCVTIMEO / SO_SNDTIMEO of handed-over sockets
};

/// Accepts on `listen_fd` until `stop()` returns true (polled every 100 ms) and gives each
/// connection whose head has arrived to `dispatch(fd, finished)`, which owns the socket (blocking
/// again, with the socket timeouts set) and calls `finished()` once it has closed it (the count
/// per remote address goes down then).
void run_front_door(int listen_fd, const FrontDoorOptions& options,
                    const std::function<void(int fd, std::function<void()> finished)>& dispatch,
                    const std::function<bool()>& stop);

}  // namespace uvbrush::server::detail
