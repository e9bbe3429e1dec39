#include "front_door.h"

#include <fcntl.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "uvbrush/server/http.h"

namespace uvbrush::server::detail {
namespace {

using Clock = std::chrono::steady_clock;

struct Pending {
  std::uint32_t generation = 0;  // tells this connection from an earlier one with the same fd
  Clock::time_point accepted, deadline;
  std::string peer;
  bool head_in = false;  // the head is complete; a small body is awaited
};

// Answers a connection the front door will not serve (best effort: the socket is non-blocking),
// reads what the client already sent (so that the close sends a FIN, not a reset that would hide
// the answer) and closes it.
void refuse(int fd, int status, const char* reason, const std::string& message) {
  const std::string body = "{\"error\":\"" + message + "\",\"type\":\"request\"}";
  const std::string r = "HTTP/1.1 " + std::to_string(status) + " " + reason +
                        "\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: " +
                        std::to_string(body.size()) + "\r\n\r\n" + body;
  [[maybe_unused]] const ssize_t n = ::send(fd, r.data(), r.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(fd, SHUT_WR);
  char sink[16384];
  for (int i = 0; i < 16 && ::recv(fd, sink, sizeof sink, MSG_DONTWAIT) > 0; ++i) {
  }
  ::close(fd);
}

std::string peer_of(const sockaddr_storage& a) {
  char buf[INET6_ADDRSTRLEN] = {0};
  if (a.ss_family == AF_INET) ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in&>(a).sin_addr, buf, sizeof buf);
  else if (a.ss_family == AF_INET6) ::inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6&>(a).sin6_addr, buf, sizeof buf);
  return buf;
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

enum class HeadState { Incomplete, HeadIn, Ready, TooLarge, LineTooLong, UriTooLong, BadLength, Closed };

// cpp-httplib reads header lines of at most 8 KiB (CPPHTTPLIB_HEADER_MAX_LENGTH, compiled into
// Debian's library) and answers a longer one with a bare 400: the front door says what it is.
constexpr std::size_t kMaxHeaderLine = 8192 - 2;

// 0 = every line fits; 1 = the request line is too long (414); 2 = a header line (431).
int long_line(std::string_view head) {
  for (size_t at = 0; at < head.size();) {
    size_t nl = head.find('\n', at);
    if (nl == std::string_view::npos) nl = head.size();
    if (nl - at > kMaxHeaderLine) return at == 0 ? 1 : 2;
    at = nl + 1;
  }
  return 0;
}

// Peeks (the bytes stay for httplib to read) whether the request head, and a small body, are in.
HeadState peek_head(int fd, const FrontDoorOptions& o, std::vector<char>& buf, std::size_t* body) {
  buf.resize(o.max_head_bytes + o.small_body_bytes + 1);
  const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_PEEK | MSG_DONTWAIT);
  if (n == 0) return HeadState::Closed;
  if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? HeadState::Incomplete : HeadState::Closed;
  const std::string_view got(buf.data(), static_cast<size_t>(n));
  const size_t end = got.find("\r\n\r\n");
  if (const int l = long_line(got.substr(0, end == std::string_view::npos ? got.size() : end)); l)
    return l == 1 ? HeadState::UriTooLong : HeadState::LineTooLong;
  if (end == std::string_view::npos) return got.size() > o.max_head_bytes ? HeadState::TooLarge : HeadState::Incomplete;
  if (end + 4 > o.max_head_bytes) return HeadState::TooLarge;
  const std::string head = lower(got.substr(0, end + 2));
  const size_t at = head.find("\r\ncontent-length:");
  *body = 0;
  if (at != std::string::npos) {
    // Read as httplib reads it (surrounding blanks trimmed) but strictly: anything but a plain
    // number is answered here, so that no spelling gets past the body deadline below.
    const size_t e = head.find("\r\n", at + 17);
    std::string len = head.substr(at + 17, e - at - 17);
    len.erase(0, len.find_first_not_of(" \t"));
    len.erase(len.find_last_not_of(" \t") + 1);
    if (len.empty() || len.size() > 15 || len.find_first_not_of("0123456789") != std::string::npos) return HeadState::BadLength;
    *body = std::stoull(len);
  }
  // A client that waits for "100 Continue" sends its body only after the head is answered.
  if (head.find("\r\nexpect: 100-continue") != std::string::npos) return HeadState::Ready;
  if (*body <= o.small_body_bytes && got.size() < end + 4 + *body) return HeadState::HeadIn;
  return HeadState::Ready;
}

// Bodies larger than small_body_bytes being read by request threads, each with its deadline.
struct BodyWatch {
  std::mutex mutex;
  std::map<int, Clock::time_point> deadline;
};

}  // namespace

void run_front_door(int listen_fd, const FrontDoorOptions& o, const std::function<void(Connection)>& dispatch,
                    const std::function<bool()>& stop) {
  const int ep = ::epoll_create1(EPOLL_CLOEXEC);
  if (ep < 0) throw std::runtime_error(std::string("epoll_create1: ") + std::strerror(errno));
  struct CloseEp {
    int fd;
    ~CloseEp() { ::close(fd); }
  } close_ep{ep};
  ::fcntl(listen_fd, F_SETFL, ::fcntl(listen_fd, F_GETFL) | O_NONBLOCK);
  constexpr std::uint64_t kListen = ~std::uint64_t(0);
  epoll_event lev{};
  lev.events = EPOLLIN;
  lev.data.u64 = kListen;
  ::epoll_ctl(ep, EPOLL_CTL_ADD, listen_fd, &lev);
  int spare = ::open("/dev/null", O_RDONLY | O_CLOEXEC);  // given up to refuse a connection at EMFILE

  std::unordered_map<int, Pending> pending;
  std::uint32_t next_generation = 1;
  auto watch = std::make_shared<BodyWatch>();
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
  auto drop = [&](int fd, int status, const char* reason, const std::string& message) {
    ::epoll_ctl(ep, EPOLL_CTL_DEL, fd, nullptr);
    count(pending[fd].peer, -1);
    pending.erase(fd);
    if (status) refuse(fd, status, reason, message);
    else ::close(fd);
  };
  auto oldest_pending = [&] {
    return std::min_element(pending.begin(), pending.end(),
                            [](const auto& a, const auto& b) { return a.second.accepted < b.second.accepted; })->first;
  };
  const auto head_time = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.head_timeout_s));
  std::vector<char> buf;
  auto examine = [&](int fd, bool hung_up) {
    std::size_t body = 0;
    const HeadState state = peek_head(fd, o, buf, &body);
    switch (state) {
      case HeadState::Incomplete:
      case HeadState::HeadIn:
        if (state == HeadState::HeadIn) pending[fd].head_in = true;
        if (hung_up) drop(fd, 0, "", "");
        break;
      case HeadState::Closed:
        drop(fd, 0, "", "");
        break;
      case HeadState::UriTooLong:
        drop(fd, 414, "URI Too Long", "the request line is longer than 8 KiB");
        break;
      case HeadState::BadLength:
        drop(fd, 400, "Bad Request", "Content-Length must be a decimal number of bytes");
        break;
      case HeadState::LineTooLong:
        drop(fd, 431, "Request Header Fields Too Large", "a header line is longer than 8 KiB");
        break;
      case HeadState::TooLarge:
        drop(fd, 431, "Request Header Fields Too Large", "the request head is larger than " + std::to_string(o.max_head_bytes >> 10) + " KiB");
        break;
      case HeadState::Ready: {
        const bool large = body > o.small_body_bytes;
        Clock::time_point until{};
        if (large) {
          std::lock_guard lock(watch->mutex);
          if (static_cast<int>(watch->deadline.size()) >= o.max_large_bodies) {
            drop(fd, 429, "Too Many Requests",
                 "server busy: " + std::to_string(o.max_large_bodies) + " uploads are being received; try again shortly");
            break;
          }
          const double seconds = std::min(static_cast<double>(body) / o.min_body_rate, 1e6);  // (a length the HTTP layer refuses)
          until = Clock::now() + head_time + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
          watch->deadline[fd] = until;
        }
        ::epoll_ctl(ep, EPOLL_CTL_DEL, fd, nullptr);
        const std::string peer = pending[fd].peer;
        pending.erase(fd);
        ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
        timeval tv{o.socket_timeout_s, 0};
        ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
        Connection c;
        c.fd = ::dup(fd);
        if (c.fd < 0) {  // out of descriptors: answer and go on
          if (large) {
            std::lock_guard lock(watch->mutex);
            watch->deadline.erase(fd);
          }
          count(peer, -1);
          refuse(fd, 503, "Service Unavailable", "out of file descriptors");
          break;
        }
        c.body_read = [watch, fd] {
          std::lock_guard lock(watch->mutex);
          watch->deadline.erase(fd);
        };
        c.finished = [watch, fd, count, peer] {
          {
            std::lock_guard lock(watch->mutex);
            watch->deadline.erase(fd);
          }
          ::close(fd);  // the original: only now may the number be reused
          count(peer, -1);
        };
        dispatch(std::move(c));
        break;
      }
    }
  };
  std::vector<epoll_event> events(256);
  // Late heads are found at least four times per head timeout (and stop() polled every 100 ms).
  const int tick_ms = std::clamp(static_cast<int>(o.head_timeout_s * 250), 5, 100);
  auto last_second = Clock::now();
  while (!stop()) {
    const int n = ::epoll_wait(ep, events.data(), static_cast<int>(events.size()), tick_ms);
    if (n < 0 && errno != EINTR) throw std::runtime_error(std::string("epoll_wait: ") + std::strerror(errno));
    const auto now = Clock::now();
    if (o.every_second && now - last_second >= std::chrono::seconds(1)) {
      last_second = now;
      o.every_second();
    }
    for (int i = 0; i < n; ++i) {
      if (events[i].data.u64 == kListen) {
        for (;;) {
          sockaddr_storage addr{};
          socklen_t len = sizeof addr;
          const int c = ::accept4(listen_fd, reinterpret_cast<sockaddr*>(&addr), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
          if (c < 0 && (errno == EMFILE || errno == ENFILE)) {  // out of descriptors
            if (!pending.empty()) {
              drop(oldest_pending(), 408, "Request Timeout", "too many connections are waiting: this one was the slowest");
              continue;
            }
            if (spare >= 0) {  // refuse the newcomer with the spare descriptor's room
              ::close(spare);
              const int x = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
              if (x >= 0) refuse(x, 503, "Service Unavailable", "out of file descriptors");
              spare = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
            }
            break;
          }
          if (c < 0) break;  // EAGAIN: all taken
          const std::string peer = peer_of(addr);
          if ((o.cap_loopback || !is_loopback(peer)) && count(peer, 0) >= o.max_per_client) {
            refuse(c, 429, "Too Many Requests", "too many connections from this address");
            continue;
          }
          if (static_cast<int>(pending.size()) >= o.max_pending)  // the oldest waiting head goes
            drop(oldest_pending(), 408, "Request Timeout", "too many connections are waiting: this one was the slowest");
          const std::uint32_t generation = next_generation++;
          pending[c] = {generation, now, now + head_time, peer, false};
          count(peer, +1);
          epoll_event ev{};
          ev.events = EPOLLIN | EPOLLRDHUP | EPOLLET;  // edge: peeked bytes stay in the socket
          ev.data.u64 = (std::uint64_t(generation) << 32) | static_cast<std::uint32_t>(c);
          ::epoll_ctl(ep, EPOLL_CTL_ADD, c, &ev);
          examine(c, false);  // data may have arrived before the registration
        }
        continue;
      }
      const int fd = static_cast<int>(events[i].data.u64 & 0xffffffffu);
      const auto it = pending.find(fd);
      if (it == pending.end() || it->second.generation != events[i].data.u64 >> 32) continue;  // an earlier connection's
      examine(fd, (events[i].events & (EPOLLRDHUP | EPOLLHUP | EPOLLERR)) != 0);
    }
    // Heads that did not arrive in time, and larger bodies that fell behind their rate.
    std::vector<std::pair<int, bool>> late;
    for (const auto& [fd, p] : pending)
      if (now >= p.deadline) late.emplace_back(fd, p.head_in);
    for (auto [fd, head_in] : late)
      drop(fd, 408, "Request Timeout", head_in ? "the request body did not arrive in time" : "the request head did not arrive in time");
    {
      std::lock_guard lock(watch->mutex);
      for (auto it = watch->deadline.begin(); it != watch->deadline.end();)
        if (now >= it->second) {
          ::shutdown(it->first, SHUT_RDWR);  // the request thread's read fails; it closes its descriptor
          it = watch->deadline.erase(it);
        } else {
          ++it;
        }
    }
  }
  for (auto& [fd, p] : pending) ::close(fd);
  if (spare >= 0) ::close(spare);
}

}  // namespace uvbrush::server::detail
