// `uvbrush serve`: the painting interface, a local web app over the same pipeline (server/).
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "common.h"
#include "uvbrush/errors.h"
#include "uvbrush/server/http.h"

namespace uvbrush::cli {

void add_serve(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("serve", "Start the local web app to paint regions and compare maps (http://127.0.0.1:8080)");
  struct Args {
    std::string mesh, host = "127.0.0.1", web_dir;
    int port = 8080, threads = 64, max_sessions = 64, max_jobs = 2, max_faces = kDefaultMaxFaces;
    double memory_budget_mb = 0, head_timeout = 10;
    std::vector<std::string> allow_hosts;
    double max_upload_mb = 512, job_time_limit = 900;
    bool open = false, allow_remote = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("MESH", a->mesh, "mesh every new browser tab starts with (optional)");
  cmd->add_option("--port", a->port, "TCP port; 0 picks a free one (printed)")->check(CLI::Range(0, 65535));
  cmd->add_option("--host", a->host, "address to bind; anything but loopback needs --allow-remote");
  cmd->add_flag("--allow-remote", a->allow_remote, "allow --host other than loopback (the API has no authentication)");
  cmd->add_flag("--open", a->open, "open the page in the default browser (xdg-open)");
  cmd->add_option("--web-dir", a->web_dir, "built front end to serve (default: the build tree's web/dist)");
  cmd->add_option("--max-upload-mb", a->max_upload_mb, "largest mesh upload")->check(finite_range(0.001, 16384));
  cmd->add_option("--max-faces", a->max_faces, "largest mesh (faces) a tab may load")->check(CLI::Range(1, 100'000'000));
  cmd->add_option("--max-sessions", a->max_sessions, "browser tabs kept at once")->check(CLI::Range(1, 100000));
  cmd->add_option("--allow-host", a->allow_hosts,
                  "with --allow-remote: a name the server may be reached by (besides IP addresses and --host); repeatable");
  cmd->add_option("--head-timeout", a->head_timeout, "seconds a request head may take to arrive (slow clients get 408)")
      ->check(finite_range(0.1, 3600));
  cmd->add_option("--memory-budget-mb", a->memory_budget_mb,
                  "estimated peak memory of all requests, tabs and jobs at once (beyond it: 429 or 413); 0 = half the RAM")
      ->check(finite_range(0, 1e9));
  cmd->add_option("--max-jobs", a->max_jobs, "jobs running at once (more get 429)")->check(CLI::Range(1, 256));
  cmd->add_option("--job-time-limit", a->job_time_limit, "seconds after which a job is cancelled")->check(finite_range(0.1, 1e6));
  cmd->add_option("--threads", a->threads, "HTTP request threads")->check(CLI::Range(2, 1024));
  cmd->callback([&action, a] {
    action = [a] {
      // An address or host name only: it is printed and handed to xdg-open.
      if (a->host.empty() ||
          a->host.find_first_not_of("0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ.:-") != std::string::npos)
        throw InvalidInput("--host '" + a->host + "': not an address or host name");
      if (!server::is_loopback(a->host)) {
        if (!a->allow_remote)
          throw InvalidInput("--host " + a->host + " is not a loopback address; the API has no authentication, so binding it needs --allow-remote");
        std::cerr << "uvbrush: WARNING: serving on " << a->host << ": anyone who can reach this address can upload meshes and run jobs\n";
      }
      server::HttpOptions h;
      h.host = a->host;
      h.port = a->port;
      h.threads = a->threads;
      h.head_timeout_s = a->head_timeout;
      h.allowed_hosts = a->allow_hosts;
      h.web_dir = a->web_dir;
      if (h.web_dir.empty() && std::filesystem::exists(std::string(UVBRUSH_WEB_DIST) + "/index.html")) h.web_dir = UVBRUSH_WEB_DIST;
      if (h.web_dir.empty()) std::cerr << "uvbrush: the web front end is not built; serving the API only\n";
      server::ApiOptions o;
      o.initial_mesh = a->mesh;
      o.max_upload_bytes = static_cast<std::size_t>(a->max_upload_mb * 1024 * 1024);
      o.max_faces = a->max_faces;
      o.max_sessions = a->max_sessions;
      o.memory_budget_bytes = static_cast<std::size_t>(a->memory_budget_mb * 1048576.0);
      o.max_jobs = a->max_jobs;
      o.job_time_limit_s = a->job_time_limit;
      server::serve(h, o, [&](int port) {
        const std::string url = "http://" + (a->host.find(':') != std::string::npos ? "[" + a->host + "]" : a->host) + ":" + std::to_string(port) + "/";
        std::cout << "uvbrush: serving on " << url << std::endl;
        if (a->open && std::system(("xdg-open '" + url + "' >/dev/null 2>&1 &").c_str()) != 0)
          std::cerr << "uvbrush: could not open a browser; open " << url << "\n";
      });
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
