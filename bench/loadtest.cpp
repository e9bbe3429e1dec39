// uvbrush-loadtest: a bounded load test of a running `uvbrush serve` on loopback.
//   uvbrush-loadtest --port 8080 [--clients 32] [--requests 50] [--deadline 180]
//                    [--slow-clients 0] [--cross-origin-clients 0] [--json]
// Each client makes a session, then mixes uploads, map jobs, status polls, live previews,
// geometry downloads and malformed requests; at the end it deletes its session. Prints requests,
// errors (5xx, transport), 4xx by kind, latency p50/p99/max and the server's memory (RSS) before,
// at its peak and after, from /api/health. Alongside them, optional attackers: slow clients
// (slowloris: a request head sent one line every second, on a fresh connection whenever the
// server closes one) and cross-origin clients (a foreign page's POSTs: Origin of another site, no
// token); what they get is counted apart. Exit 1 when a well-behaved client saw a 5xx or a
// transport error, or when an attacker's request was served.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"

#include <httplib.h>  // last: its <resolv.h> defines `_res`, which Eigen's headers use

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  CLI::App app{"uvbrush-loadtest: bounded load on a running uvbrush serve"};
  int port = 8080, clients = 32, per_client = 50, slow_clients = 0, cross_clients = 0;
  double deadline_s = 180, min_seconds = 0;
  std::string host = "127.0.0.1";
  bool as_json = false;
  app.add_option("--host", host);
  app.add_option("--port", port)->required();
  app.add_option("--clients", clients)->check(CLI::Range(1, 1024));
  app.add_option("--requests", per_client, "requests per client")->check(CLI::Range(1, 100000));
  app.add_option("--deadline", deadline_s, "hard stop in seconds");
  app.add_option("--min-seconds", min_seconds, "clients go on past --requests until this long has passed (for the attackers to bite)");
  app.add_option("--slow-clients", slow_clients, "slowloris connections held during the run")->check(CLI::Range(0, 4096));
  app.add_option("--cross-origin-clients", cross_clients, "clients posting as a foreign page")->check(CLI::Range(0, 1024));
  app.add_flag("--json", as_json);
  CLI11_PARSE(app, argc, argv);

  const std::string small = uvbrush::io::obj_text(uvbrush::generate_cube(10), nullptr);   // 1200 faces
  const std::string medium = uvbrush::io::obj_text(uvbrush::generate_torus(40), nullptr); // 3200 faces, genus 1
  auto health = [&] {
    httplib::Client c(host, port);
    const auto r = c.Get("/api/health");
    return r && r->status == 200 ? json::parse(r->body) : json();
  };
  const json before = health();
  if (before.is_null()) {
    std::cerr << "uvbrush-loadtest: no server at " << host << ":" << port << "\n";
    return 2;
  }
  std::string token;  // the API token, from the page as a script reads it
  {
    httplib::Client c(host, port);
    const auto r = c.Get("/");
    if (r) token = r->get_header_value("X-Uvbrush-Token");
  }

  std::mutex m;
  std::vector<double> latency_ms;
  std::map<int, int> by_status;
  std::atomic<int> transport{0};
  std::map<std::string, int> by_error;
  std::atomic<long> peak_rss{before.value("rss_bytes", 0L)};
  std::atomic<bool> stop{false};
  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::duration<double>(deadline_s);

  std::thread sampler([&] {  // the server's memory while the load runs
    while (!stop) {
      const json h = health();
      if (!h.is_null()) peak_rss = std::max(peak_rss.load(), h.value("rss_bytes", 0L));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });

  // Attackers. Slow clients: each keeps one connection trickling header lines (a new one when the
  // server drops it); counted: connections opened and how the server ended them.
  std::atomic<long> slow_opened{0}, slow_dropped{0}, cross_requests{0}, cross_served{0};
  std::vector<std::thread> attackers;
  for (int k = 0; k < slow_clients; ++k)
    attackers.emplace_back([&] {
      while (!stop) {
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<std::uint16_t>(port));
        ::inet_pton(AF_INET, host.c_str(), &a.sin_addr);
        if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
          ::close(fd);
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
          continue;
        }
        ++slow_opened;
        const std::string head = "GET /api/health HTTP/1.1\r\nHost: " + host + ":" + std::to_string(port) + "\r\n";
        bool alive = ::send(fd, head.data(), head.size(), MSG_NOSIGNAL) > 0;
        while (alive && !stop) {
          for (int t = 0; t < 10 && !stop; ++t) std::this_thread::sleep_for(std::chrono::milliseconds(100));
          alive = ::send(fd, "X-Slow: 1\r\n", 11, MSG_NOSIGNAL) > 0;
          char b;
          if (::recv(fd, &b, 1, MSG_DONTWAIT | MSG_PEEK) >= 0) alive = false;  // answered (408) or closed
        }
        if (!stop) ++slow_dropped;
        ::close(fd);
      }
    });
  for (int k = 0; k < cross_clients; ++k)
    attackers.emplace_back([&] {
      httplib::Client c(host, port);
      c.set_read_timeout(60, 0);
      const httplib::Headers foreign{{"Origin", "http://attacker.example"}, {"Sec-Fetch-Site", "cross-site"}};
      while (!stop) {
        for (const char* path : {"/api/session", "/api/generate?session=x", "/api/jobs/param?session=x"}) {
          const auto r = c.Post(path, foreign, "{}", "text/plain");
          ++cross_requests;
          if (r && r->status < 400) ++cross_served;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });

  std::vector<std::thread> threads;
  for (int k = 0; k < clients; ++k)
    threads.emplace_back([&, k] {
      httplib::Client c(host, port);
      c.set_read_timeout(60, 0);
      c.set_default_headers({{"X-Uvbrush-Token", token}});
      auto call = [&](auto&& f) -> httplib::Result {
        const auto t = Clock::now();
        httplib::Result r = f();
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
        std::lock_guard lock(m);
        latency_ms.push_back(ms);
        if (!r) ++transport, ++by_error[httplib::to_string(r.error())];
        else ++by_status[r->status];
        return r;
      };
      const auto sr = call([&] { return c.Post("/api/session", "", "application/json"); });
      if (!sr || sr->status != 200) return;
      const std::string q = "?session=" + json::parse(sr->body)["session"].get<std::string>();
      const auto busy_until = t0 + std::chrono::duration<double>(min_seconds);
      for (int i = 1; (i < per_client - 1 || Clock::now() < busy_until) && Clock::now() < deadline; ++i) {
        switch ((i + k) % 10) {
          case 0: call([&] { return c.Post(("/api/load" + q + "&name=cube.obj").c_str(), small, "application/octet-stream"); }); break;
          case 1: call([&] { return c.Post(("/api/load" + q + "&name=torus.obj").c_str(), medium, "application/octet-stream"); }); break;
          case 2: case 5: call([&] { return c.Post(("/api/jobs/param" + q).c_str(), "{}", "application/json"); }); break;
          case 3: case 6: call([&] { return c.Get(("/api/job" + q).c_str()); }); break;
          case 4: call([&] { return c.Post(("/api/preview" + q).c_str(), R"({"selection":{"adjust":[0,1,2,3,4,5,6,7,8,9]}})", "application/json"); }); break;
          case 7: call([&] { return c.Get(("/api/geometry" + q).c_str()); }); break;
          case 8: call([&] { return c.Post(("/api/generate" + q).c_str(), "{\"shape\": ", "application/json"); }); break;  // malformed
          default: call([&] { return c.Get(("/api/state" + q).c_str()); }); break;
        }
      }
      call([&] { return c.Delete(("/api/session" + q).c_str()); });
    });
  for (auto& t : threads) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  stop = true;
  sampler.join();
  for (auto& t : attackers) t.join();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const json after = health();

  std::sort(latency_ms.begin(), latency_ms.end());
  auto pct = [&](double p) { return latency_ms.empty() ? 0.0 : latency_ms[std::min(latency_ms.size() - 1, static_cast<std::size_t>(p / 100 * latency_ms.size()))]; };
  int e5 = 0;
  json statuses = json::object();
  for (auto [s, n] : by_status) {
    statuses[std::to_string(s)] = n;
    if (s >= 500) e5 += n;
  }
  const json out{{"clients", clients},
                 {"requests", latency_ms.size()},
                 {"wall_s", wall},
                 {"statuses", statuses},
                 {"server_errors_5xx", e5},
                 {"transport_errors", transport.load()},
                 {"transport_error_kinds", by_error},
                 {"latency_ms", {{"p50", pct(50)}, {"p99", pct(99)}, {"max", latency_ms.empty() ? 0 : latency_ms.back()}}},
                 {"server_rss_mb", {{"before", before.value("rss_bytes", 0L) / 1048576.0},
                                    {"peak", peak_rss.load() / 1048576.0},
                                    {"after", after.value("rss_bytes", 0L) / 1048576.0}}},
                 {"sessions_after", after.value("sessions", -1)},
                 {"slow_clients", {{"clients", slow_clients}, {"connections", slow_opened.load()}, {"dropped_by_server", slow_dropped.load()}}},
                 {"cross_origin", {{"clients", cross_clients}, {"requests", cross_requests.load()}, {"served", cross_served.load()}}},
                 {"memory_budget_peak_mb", after.contains("memory_budget") ? after["memory_budget"].value("peak_bytes", 0.0) / 1048576.0 : 0.0}};
  if (as_json) {
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << std::fixed << std::setprecision(1) << "requests " << out["requests"] << " from " << clients << " clients in " << wall
              << " s\nstatuses " << statuses.dump() << "\n5xx " << e5 << ", transport errors " << transport.load() << " " << json(by_error).dump() << "\nlatency p50 "
              << pct(50) << " ms, p99 " << pct(99) << " ms, max " << out["latency_ms"]["max"].get<double>() << " ms\nserver RSS "
              << out["server_rss_mb"]["before"].get<double>() << " MB before, " << out["server_rss_mb"]["peak"].get<double>() << " MB peak, "
              << out["server_rss_mb"]["after"].get<double>() << " MB after; sessions left " << out["sessions_after"] << "\n";
    if (slow_clients > 0)
      std::cout << "slow clients " << slow_clients << ": " << slow_opened.load() << " connections, " << slow_dropped.load() << " dropped by the server\n";
    if (cross_clients > 0)
      std::cout << "cross-origin clients " << cross_clients << ": " << cross_requests.load() << " requests, " << cross_served.load() << " served\n";
  }
  return e5 == 0 && transport == 0 && cross_served == 0 ? 0 : 1;
}
