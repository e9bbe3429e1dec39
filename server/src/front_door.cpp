#include "front_door.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace uvbrush::server::detail {
namespace {

using Clock = std::chrono::steady_clock;

struct Pending {
  Clock::time_point accepted, deadline;
  std::string peer;
};

// Answers a connection the front door will not serve (best effort: the socket is non-blocking)
// and closes it.
void refuse(int fd, int status, const char* reason, const char* message) {
  const std::string body = std::string("{\"error\":\"") + message + "\",\"type\":\"request\"}";
  const std::string r = "HTTP/1.1 " + std::to_string(status) + " " + reason +
                        "\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: " +
                        std::to_string(body.size()) + "\r\n\r\n" + body;
  [[maybe_unused]] const ssize_t n = ::send(fd, r.data(), r.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

std::string peer_of(const sockaddr_storage& a) {
  char buf[INET6_ADDRSTRLEN] = {0};
  if (a.ss_family == AF_INET) ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in&>(a).sin_addr, buf, sizeof buf);
  else if (a.ss_family == AF_INET6) ::inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6&>(a).sin6_addr, buf, sizeof buf);
  return buf;
}

bool loopback_peer(const std::string& p) { return p.rfind("127.", 0) == 0 || p == "::1" || p.rfind("::ffff:127.", 0) == 0; }

// The Content-Length of a complete head, or 0 when it has none.
std::size_t content_length(std::string_view head) {
  std::string lower(head);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const size_t at = lower.find("\r\ncontent-length:");
  if (at == std::string::npos) return 0;
  return static_cast<std::size_t>(std::strtoull(lower.c_str() + at + 17, nullptr, 10));
}

enum class HeadState { Incomplete, Ready, TooLarge, Closed };

// Peeks (the bytes stay for httplib to read) whether the request head, and a small body, are in.
HeadState peek_head(int fd, const FrontDoorOptions& o, std::vector<char>& buf) {
  buf.resize(o.max_head_bytes + o.small_body_bytes + 1);
  const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_PEEK | MSG_DONTWAIT);
  if (n == 0) return HeadState::Closed;
  if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? HeadState::Incomplete : HeadState::Closed;
  const std::string_view got(buf.data(), static_cast<size_t>(n));
  const size_t end = got.find("\r\n\r\n");
  if (end == std::string_view::npos) return got.size() > o.max_head_bytes ? HeadState::TooLarge : HeadState::Incomplete;
  if (end + 4 > o.max_head_bytes) return HeadState::TooLarge;
  const std::size_t body = content_length(got.substr(0, end + 2));
  if (body <= o.small_body_bytes && got.size() < end + 4 + body) return HeadState::Incomplete;
  return HeadState::Ready;
}

}  // namespace

void run_front_door(int listen_fd, const FrontDoorOptions& o,
                    const std::function<void(int fd, std::function<void()> finished)>& dispatch,
                    const std::function<bool()>& stop) {
  const int ep = ::epoll_create1(EPOLL_CLOEXEC);
  if (ep < 0) throw std::runtime_error("epoll_create1 failed");
  struct CloseEp {
    int fd;
    ~CloseEp() { ::close(fd); }
  } close_ep{ep};
  const int lflags = ::fcntl(listen_fd, F_GETFL);
  ::fcntl(listen_fd, F_SETFL, lflags | O_NONBLOCK);
  epoll_event lev{};
  lev.events = EPOLLIN;
  lev.data.fd = listen_fd;
  ::epoll_ctl(ep, EPOLL_CTL_ADD, listen_fd, &lev);

  std::unordered_map<int, Pending> pending;
  // Connections per remote address, pending and handed over (shared with the request threads).
  auto per_client = std::make_shared<std::pair<std::mutex, std::map<std::string, int>>>();
  auto count = [per_client](const std::string& peer, int delta) {
    std::lock_guard lock(per_client->first);
    int& n = per_client->second[peer];
    n += delta;
    const int now = n;
    if (n <= 0) per_client->second.erase(peer);
    return now;
  };
  auto drop = [&](int fd, int status, const char* reason, const char* message) {
    ::epoll_ctl(ep, EPOLL_CTL_DEL, fd, nullptr);
    count(pending[fd].peer, -1);
    pending.erase(fd);
    if (status) refuse(fd, status, reason, message);
    else ::close(fd);
  };
  std::vector<char> buf;
  // `hung_up`: the peer will send nothing more (its unread bytes still peek, so EOF never shows).
  auto examine = [&](int fd, bool hung_up) {
    switch (peek_head(fd, o, buf)) {
      case HeadState::Incomplete:
        if (hung_up) drop(fd, 0, "", "");
        break;
      case HeadState::Closed:
        drop(fd, 0, "", "");
        break;
      case HeadState::TooLarge:
        drop(fd, 431, "Request Header Fields Too Large", "the request head is too large");
        break;
      case HeadState::Ready: {
        ::epoll_ctl(ep, EPOLL_CTL_DEL, fd, nullptr);
        const std::string peer = pending[fd].peer;
        pending.erase(fd);
        ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
        timeval tv{o.socket_timeout_s, 0};
        ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
        dispatch(fd, [count, peer] { count(peer, -1); });
        break;
      }
    }
  };
  std::vector<epoll_event> events(256);
  const auto timeout = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.head_timeout_s));
  // Late heads are found at least four times per head timeout (and stop() polled every 100 ms).
  const int tick_ms = std::clamp(static_cast<int>(o.head_timeout_s * 250), 5, 100);
  while (!stop()) {
    const int n = ::epoll_wait(ep, events.data(), static_cast<int>(events.size()), tick_ms);
    if (n < 0 && errno != EINTR) break;
    const auto now = Clock::now();
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == listen_fd) {
        for (;;) {
          sockaddr_storage addr{};
          socklen_t len = sizeof addr;
          const int c = ::accept4(listen_fd, reinterpret_cast<sockaddr*>(&addr), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
          if (c < 0 && (errno == EMFILE || errno == ENFILE) && !pending.empty()) {  // out of descriptors
            auto oldest = std::min_element(pending.begin(), pending.end(),
                                           [](const auto& a, const auto& b) { return a.second.accepted < b.second.accepted; });
            drop(oldest->first, 408, "Request Timeout", "too many connections are waiting: this one was the slowest");
            continue;
          }
          if (c < 0) break;  // EAGAIN: all taken
          const std::string peer = peer_of(addr);
          if ((o.cap_loopback || !loopback_peer(peer)) && count(peer, 0) >= o.max_per_client) {
            refuse(c, 429, "Too Many Requests", "too many connections from this address");
            continue;
          }
          if (static_cast<int>(pending.size()) >= o.max_pending) {  // the oldest waiting head goes
            auto oldest = std::min_element(pending.begin(), pending.end(),
                                           [](const auto& a, const auto& b) { return a.second.accepted < b.second.accepted; });
            drop(oldest->first, 408, "Request Timeout", "too many connections are waiting: this one was the slowest");
          }
          pending[c] = {now, now + timeout, peer};
          count(peer, +1);
          epoll_event ev{};
          ev.events = EPOLLIN | EPOLLRDHUP | EPOLLET;  // edge: peeked bytes stay in the socket
          ev.data.fd = c;
          ::epoll_ctl(ep, EPOLL_CTL_ADD, c, &ev);
          examine(c, false);  // data may have arrived before the registration
        }
        continue;
      }
      if (pending.count(fd)) examine(fd, (events[i].events & (EPOLLRDHUP | EPOLLHUP | EPOLLERR)) != 0);
    }
    // Heads that did not arrive in time.
    std::vector<int> late;
    for (const auto& [fd, p] : pending)
      if (now >= p.deadline) late.push_back(fd);
    for (int fd : late) drop(fd, 408, "Request Timeout", "the request head did not arrive in time");
  }
  for (auto& [fd, p] : pending) ::close(fd);
}

}  // namespace uvbrush::server::detail
