// `uvbrush batch`: flags -> io::BatchOptions, one io::run_batch(), a progress line and a summary.
#include <unistd.h>

#include <cmath>
#include <iomanip>
#include <sstream>

#include "common.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/batch.h"

namespace uvbrush::cli {
namespace {

std::string joined(const std::vector<std::string>& list, const std::string& prefix, const std::string& sep) {
  std::string s;
  for (const std::string& e : list) s += (s.empty() ? "" : sep) + prefix + e;
  return s;
}

std::string duration_text(double s) {
  std::ostringstream o;
  if (s >= 3600) o << static_cast<int>(s / 3600) << " h " << static_cast<int>(std::fmod(s, 3600) / 60) << " min";
  else if (s >= 60) o << static_cast<int>(s / 60) << " min " << static_cast<int>(std::fmod(s, 60)) << " s";
  else o << std::fixed << std::setprecision(1) << s << " s";
  return o.str();
}

}  // namespace

void add_batch(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "batch",
      "Many meshes into geometry images (OpenEXR), resumably, one worker process per mesh\n"
      "  example: uvbrush batch meshes/ --out gim/ --jobs $(nproc) --grid 64\n"
      "  results: one JSON line per mesh in OUT/results.jsonl; files in OUT/<id>/");
  struct Args {
    io::BatchOptions options;
    std::vector<std::string> manifests;
    std::string shard;
    AssistFlags assist;
    bool no_hausdorff = false, quiet = false, json = false;
  };
  auto a = std::make_shared<Args>();
  io::BatchOptions& o = a->options;
  cmd->add_option("INPUTS", o.inputs, "mesh files, folders (searched recursively for " + joined(io::batch_mesh_extensions(), ".", " ") + ") or manifests (.jsonl)");
  cmd->add_option("--out", o.out, "output folder (created)")->required();
  cmd->add_option("--jobs", o.jobs, "meshes at once, each in its own process (0 = one per core)")->capture_default_str();
  cmd->add_option("--grid", o.grid, "geometry image size n (n x n samples)")->capture_default_str();
  cmd->add_option("--selection-dir", o.selection_dir, "folder of selections: <id>.json is the R_a / R_f of mesh <id>");
  cmd->add_flag("--resume", o.resume, "continue an earlier run into --out: skip the meshes its done.json markers say are finished (with the same settings)");
  cmd->add_flag("--retry-failed", o.retry_failed, "with --resume: run the meshes recorded failed or timeout again");
  cmd->add_option("--manifest", a->manifests,
                  "JSON lines {\"mesh\": path, \"selection\": path?, \"id\": name?, \"meta\": {...}?} (paths relative to the manifest; meta is copied into the result line); repeatable");
  cmd->add_option("--shard", a->shard, "I/K: process only the I-th of K deterministic slices (e.g. $SLURM_ARRAY_TASK_ID/K)");
  cmd->add_option("--time-limit", o.time_limit_s, "seconds per mesh before it is killed and recorded as timeout (0 = none)")
      ->capture_default_str();
  cmd->add_option("--max-faces", o.max_faces, "meshes with more faces are refused")->capture_default_str();
  cmd->add_option("--format", o.format, "the map file: " + joined(io::writable_mesh_formats(), "", ", "))->capture_default_str();
  cmd->add_flag("--npy", o.npy, "also write the geometry images as NumPy .npy (n x n x 3 float32)");
  cmd->add_flag("--no-hausdorff", a->no_hausdorff, "skip the Metro distance of each remesh");
  add_assist_flags(cmd, a->assist);
  cmd->add_flag("--quiet", a->quiet, "no progress on stderr");
  cmd->add_flag("--json", a->json, "print the summary as one JSON object on stdout");
  cmd->callback([&action, a] {
    action = [a] {
      io::BatchOptions o = a->options;
      o.manifests = a->manifests;
      if (o.inputs.empty() && o.manifests.empty()) throw InvalidOption("batch: give mesh files, folders or --manifest");
      if (!a->shard.empty()) {
        int i = -1, k = 0;
        char slash = 0;
        std::istringstream s(a->shard);
        if (!(s >> i >> slash >> k) || slash != '/' || !s.eof())
          throw InvalidOption("--shard: '" + a->shard + "' is not I/K");
        o.shard_index = i, o.shard_count = k;
      }
      if (o.retry_failed && !o.resume) throw InvalidOption("--retry-failed needs --resume");
      o.assist = a->assist.resolve();
      if (a->no_hausdorff) o.evaluate = false;
      const bool tty = ::isatty(2);
      if (!a->quiet)
        o.on_progress = [tty](const io::BatchProgress& p) {
          const double rate = p.elapsed_s > 0 ? p.done / p.elapsed_s * 60 : 0;
          const double eta = p.done > 0 ? p.elapsed_s / p.done * (p.todo - p.done) : 0;
          const nlohmann::json& r = *p.result;
          if (tty) {
            std::cerr << "\rbatch: " << p.done << "/" << p.todo << " done, " << p.failed << " not ok, " << std::fixed
                      << std::setprecision(1) << rate << " meshes/min, ETA " << duration_text(eta) << "      "
                      << std::defaultfloat << (p.done == p.todo ? "\n" : "") << std::flush;
          } else {
            std::cerr << "batch: [" << p.done << "/" << p.todo << "] " << r["id"].get<std::string>() << ": "
                      << r["status"].get<std::string>();
            if (r["message"].is_string()) std::cerr << ": " << r["message"].get<std::string>();
            std::cerr << " (" << std::fixed << std::setprecision(2) << r["time_ms"].value("total", 0.0) / 1000 << " s)\n"
                      << std::defaultfloat;
          }
        };
      const io::BatchSummary s = io::run_batch(o);
      const int done = s.ok + s.refused + s.failed + s.timeout;
      const double rate = s.seconds > 0 ? done / s.seconds * 60 : 0;
      if (a->json) {
        print_json({{"total", s.total}, {"skipped", s.skipped}, {"ok", s.ok}, {"refused", s.refused}, {"failed", s.failed},
                    {"timeout", s.timeout}, {"seconds", s.seconds}, {"meshes_per_minute", rate},
                    {"shard", std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count)},
                    {"results", o.out + "/results.jsonl"}, {"uvbrush_version", version()}});
      } else {
        std::cout << "batch: " << s.total << " meshes in shard " << o.shard_index << "/" << o.shard_count << ": " << s.ok << " ok, "
                  << s.refused << " refused, " << s.failed << " failed, " << s.timeout << " timeout, " << s.skipped
                  << " skipped (done earlier); " << duration_text(s.seconds) << ", " << std::fixed << std::setprecision(1) << rate
                  << " meshes/min\nresults: " << o.out << "/results.jsonl\n";
      }
      return kOk;
    };
  });
}

}  // namespace uvbrush::cli
