// `uvbrush batch`: many meshes into geometry images, one worker process per mesh, resumable and
// shardable. The coordinator only lists, forks, waits and records; every mesh runs the Project
// pipeline in its own process.
#include "uvbrush/io/batch.h"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/version.h"

namespace uvbrush::io {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

std::string sanitize_id(std::string s) {
  for (size_t at = s.find('/'); at != std::string::npos; at = s.find('/', at + 2)) s.replace(at, 1, "__");
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) c = '_';
  if (s.empty() || s[0] == '.') s = "_" + s;  // never a hidden or empty folder name
  return s;
}

bool is_mesh_file(const fs::path& p) {
  const std::string ext = mesh_format_of(p.string());
  const auto& exts = batch_mesh_extensions();
  return std::find(exts.begin(), exts.end(), ext) != exts.end();
}

struct Candidate {
  std::string id, mesh, selection, ext;
  bool explicit_id = false;
};

void read_manifest(const std::string& path, std::vector<Candidate>& out) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open the manifest");
  const fs::path base = fs::path(path).parent_path();
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception&) {
      throw IoError(path + ":" + std::to_string(no) + ": not a JSON object");
    }
    if (!j.is_object() || !j.contains("mesh") || !j["mesh"].is_string())
      throw IoError(path + ":" + std::to_string(no) + ": needs {\"mesh\": path, \"selection\": path?, \"id\": name?}");
    for (const auto& [k, v] : j.items())
      if (k != "mesh" && k != "selection" && k != "id") throw IoError(path + ":" + std::to_string(no) + ": unknown key \"" + k + "\"");
    Candidate c;
    const fs::path mesh = j["mesh"].get<std::string>();
    c.mesh = (mesh.is_absolute() ? mesh : base / mesh).lexically_normal().string();
    c.ext = mesh_format_of(c.mesh);
    if (j.contains("selection")) {
      if (!j["selection"].is_string()) throw IoError(path + ":" + std::to_string(no) + ": \"selection\" must be a path");
      const fs::path sel = j["selection"].get<std::string>();
      c.selection = (sel.is_absolute() ? sel : base / sel).lexically_normal().string();
    }
    if (j.contains("id")) {
      if (!j["id"].is_string() || j["id"].get<std::string>().empty())
        throw IoError(path + ":" + std::to_string(no) + ": \"id\" must be a non-empty string");
      c.id = sanitize_id(j["id"].get<std::string>());
      c.explicit_id = true;
    } else {
      c.id = sanitize_id(fs::path(c.mesh).stem().string());
    }
    out.push_back(std::move(c));
  }
}

/// Appends one line with a single write() (shards may append to the same file) and flushes it to disk.
void append_line(const fs::path& path, const nlohmann::json& j) {
  const std::string s = j.dump() + "\n";
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) throw IoError(path.string() + ": cannot open (" + std::strerror(errno) + ")");
  const ssize_t n = ::write(fd, s.data(), s.size());
  const int err = errno;
  ::fdatasync(fd);
  ::close(fd);
  if (n != static_cast<ssize_t>(s.size())) throw IoError(path.string() + ": cannot append (" + std::strerror(err) + ")");
}

/// Ids with a parseable line in results.jsonl (unparseable lines are ignored).
std::set<std::string> recorded_ids(const fs::path& results) {
  std::set<std::string> ids;
  std::ifstream in(results);
  std::string line;
  while (std::getline(in, line)) {
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      if (j.is_object() && j.contains("id") && j["id"].is_string()) ids.insert(j["id"].get<std::string>());
    } catch (const std::exception&) {
    }
  }
  return ids;
}

/// The finished-marker of `dir` when it is complete: parses, names `id`, and every output it
/// lists exists.
std::optional<nlohmann::json> finished_marker(const fs::path& dir, const std::string& id) {
  std::ifstream in(dir / "done.json");
  if (!in) return std::nullopt;
  try {
    nlohmann::json j = nlohmann::json::parse(in);
    if (!j.is_object() || j.value("id", std::string()) != id) return std::nullopt;
    if (j.contains("outputs") && j["outputs"].is_object())
      for (const auto& [k, v] : j["outputs"].items())
        if (!v.is_string() || !fs::exists(dir / v.get<std::string>())) return std::nullopt;
    return j;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

nlohmann::json base_line(const BatchItem& item) {
  nlohmann::json j;
  j["id"] = item.id;
  j["mesh"] = item.mesh;
  j["selection"] = item.selection.empty() ? nlohmann::json() : nlohmann::json(item.selection);
  j["status"] = "failed";
  for (const char* k : {"message", "error_type", "stage", "vertices", "faces", "L2_stretch", "Linf_stretch", "flipped",
                        "initial_L2_stretch", "hausdorff", "map", "grid", "outputs"})
    j[k] = nullptr;
  j["repairs"] = nlohmann::json::array();
  j["time_ms"] = nlohmann::json::object();
  j["uvbrush_version"] = version();
  return j;
}

std::string last_line_of(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last.size() > 300 ? last.substr(0, 300) + "..." : last;
}

std::string random_suffix() {
  static unsigned counter = 0;
  return std::to_string(::getpid()) + "-" + std::to_string(++counter);
}

}  // namespace

const std::vector<std::string>& batch_mesh_extensions() {
  static const std::vector<std::string> exts = {"obj", "off", "ply", "stl", "gltf", "glb"};
  return exts;
}

void check_options(const BatchOptions& o) {
  if (o.out.empty()) throw InvalidOption("batch: the output folder is not set");
  if (o.jobs < 0 || o.jobs > 1024) throw InvalidOption("jobs " + std::to_string(o.jobs) + " is outside [0, 1024] (0 = one per core)");
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw InvalidOption("shard " + std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count) +
                        " is not I/K with 0 <= I < K");
  if (!(o.time_limit_s >= 0) || o.time_limit_s > 1e7) throw InvalidOption("time limit " + std::to_string(o.time_limit_s) + " s is outside [0, 1e7] (0 = none)");
  if (o.max_faces < 1) throw InvalidOption("max faces " + std::to_string(o.max_faces) + " is below 1");
  const auto fmts = writable_mesh_formats();
  if (std::find(fmts.begin(), fmts.end(), o.format) == fmts.end())
    throw InvalidOption("format '" + o.format + "' is not one of obj, glb, gltf, ply");
  RemeshOptions r;
  r.grid = o.grid;
  check_options(r);
  ParamOptions m = o.map;
  m.grid = o.grid;
  if (m.domain != Domain::Square) throw InvalidOption("batch: geometry images need the square domain");
  check_options(m);
  check_options(o.assist);
}

std::vector<BatchItem> collect_batch_items(const BatchOptions& o) {
  std::vector<Candidate> cands;
  for (const std::string& in : o.inputs) {
    std::error_code ec;
    if (!fs::exists(in, ec)) throw IoError(in + ": no such file or folder");
    if (fs::is_directory(in, ec)) {
      std::vector<fs::path> files;
      for (auto it = fs::recursive_directory_iterator(in, fs::directory_options::skip_permission_denied, ec);
           it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) throw IoError(in + ": cannot list (" + ec.message() + ")");
        if (it->is_regular_file(ec) && is_mesh_file(it->path())) files.push_back(it->path());
      }
      std::sort(files.begin(), files.end());
      for (const fs::path& f : files) {
        Candidate c;
        c.mesh = f.lexically_normal().string();
        c.ext = mesh_format_of(c.mesh);
        c.id = sanitize_id(f.lexically_normal().lexically_relative(fs::path(in).lexically_normal()).replace_extension().generic_string());
        cands.push_back(std::move(c));
      }
    } else if (mesh_format_of(in) == "jsonl") {
      read_manifest(in, cands);
    } else {
      Candidate c;
      c.mesh = fs::path(in).lexically_normal().string();
      c.ext = mesh_format_of(c.mesh);
      c.id = sanitize_id(fs::path(in).stem().string());
      cands.push_back(std::move(c));
    }
  }
  if (cands.empty()) throw InvalidInput("batch: the inputs hold no mesh file (." + std::string("obj, .off, .ply, .stl, .gltf, .glb") + ")");
  // The same file given twice (a folder and a file in it) is one item.
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) { return std::tie(a.id, a.mesh) < std::tie(b.id, b.mesh); });
  cands.erase(std::unique(cands.begin(), cands.end(),
                          [](const Candidate& a, const Candidate& b) { return a.id == b.id && a.mesh == b.mesh && a.selection == b.selection; }),
              cands.end());
  std::map<std::string, int> count;
  for (const Candidate& c : cands) ++count[c.id];
  for (Candidate& c : cands)
    if (count[c.id] > 1 && !c.explicit_id) c.id += "_" + c.ext;
  std::map<std::string, std::string> seen;
  std::vector<BatchItem> items;
  for (Candidate& c : cands) {
    const auto [it, fresh] = seen.emplace(c.id, c.mesh);
    if (!fresh) throw IoError("batch: " + it->second + " and " + c.mesh + " both get the id '" + c.id + "' (give ids in a manifest)");
    BatchItem item{c.id, c.mesh, c.selection};
    if (item.selection.empty() && !o.selection_dir.empty()) {
      const fs::path sel = fs::path(o.selection_dir) / (c.id + ".json");
      std::error_code ec;
      if (fs::exists(sel, ec)) item.selection = sel.string();
    }
    items.push_back(std::move(item));
  }
  std::sort(items.begin(), items.end(), [](const BatchItem& a, const BatchItem& b) { return a.id < b.id; });
  return items;
}

bool in_shard(const std::string& id, int index, int count) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : id) h = (h ^ c) * 1099511628211ull;
  return static_cast<int>(h % static_cast<std::uint64_t>(count)) == index;
}

nlohmann::json process_batch_item(const BatchItem& item, const BatchOptions& o, const std::string& dir) {
  nlohmann::json line = base_line(item);
  nlohmann::json& t = line["time_ms"];
  const auto t_all = Clock::now();
  std::string stage = "load";
  bool input_problem = true;  // errors before the map are the input's: "refused"
  try {
    auto t0 = Clock::now();
    LoadedMesh in = load_mesh(item.mesh);
    line["vertices"] = in.mesh.n_vertices();
    line["faces"] = in.mesh.n_faces();
    if (in.mesh.n_faces() > o.max_faces)
      throw InvalidInput(std::to_string(in.mesh.n_faces()) + " faces, more than the batch's limit of " + std::to_string(o.max_faces));
    t["load"] = ms_since(t0);
    stage = "prepare", t0 = Clock::now();
    Project project(std::move(in.mesh));
    line["repairs"] = project.prepared().repairs;
    t["prepare"] = ms_since(t0);
    RegionSets sel;
    if (!item.selection.empty()) {
      stage = "selection";
      sel = read_selection(item.selection);
      project.check_regions(sel);
    }
    stage = "map", t0 = Clock::now();
    ParamOptions po = o.map;
    po.grid = o.grid;
    po = project.seam_options(po, sel);  // the map's own InvalidInput (no square fits...) is the input's too
    const auto initial = project.map(po);
    t["map"] = ms_since(t0);
    input_problem = false;
    line["initial_L2_stretch"] = initial->metrics.l2_stretch;
    UvMap uv = initial->uv;
    UvMetrics metrics = initial->metrics;
    MapSlot slot = MapSlot::Initial;
    nlohmann::json report;
    report["uvbrush_version"] = version();
    report["input"] = to_json(project.mesh(), project.prepared().report);
    report["input"]["repairs"] = project.prepared().repairs;
    report["map"] = to_json(*initial, po);
    if (!sel.adjust.empty() || !sel.fixed.empty()) {
      stage = "assist", t0 = Clock::now();
      AssistOptions ao = o.assist;
      if (sel.adjust_ratio > 0) ao.adjust_ratio = sel.adjust_ratio;
      const auto a = project.assist(sel, ao);
      t["assist"] = ms_since(t0);
      uv = a->uv, metrics = a->metrics, slot = slot_of(ao.solver);
      report["assist"] = to_json(*a, *initial, ao);
    }
    line["map"] = to_string(slot);
    line["L2_stretch"] = metrics.l2_stretch;
    line["Linf_stretch"] = metrics.linf_stretch;
    line["flipped"] = metrics.flipped;
    stage = "remesh", t0 = Clock::now();
    RemeshOptions ro;
    ro.grid = o.grid;
    ro.evaluate = o.evaluate;
    const auto rm = project.remesh(slot, ro, sel);
    t["remesh"] = ms_since(t0);
    for (const auto& [k, v] : rm->time_ms)
      if (k.find("hausdorff") != std::string::npos) t[k] = v;
    line["grid"] = rm->n;
    if (rm->hausdorff)
      line["hausdorff"] = {{"max", rm->hausdorff->max}, {"mean", rm->hausdorff->mean}, {"diag", rm->hausdorff->diag}};
    report["remesh"] = to_json(*rm);
    stage = "write", t0 = Clock::now();
    const fs::path d(dir);
    nlohmann::json outputs;
    outputs["map"] = "map." + o.format;
    write_mesh((d / outputs["map"].get<std::string>()).string(), initial->mesh, &uv);
    outputs["positions"] = "geometry_image.exr";
    outputs["normals"] = "normals.exr";
    write_geometry_image_exr((d / "geometry_image.exr").string(), (d / "normals.exr").string(), rm->remesh.image);
    if (o.npy) {
      outputs["positions_npy"] = "geometry_image.npy";
      outputs["normals_npy"] = "normals.npy";
      write_geometry_image_npy((d / "geometry_image.npy").string(), (d / "normals.npy").string(), rm->remesh.image);
    }
    outputs["report"] = "report.json";
    line["outputs"] = outputs;
    t["write"] = ms_since(t0);
    t["total"] = ms_since(t_all);
    line["status"] = "ok";
    line["stage"] = nullptr;
    report["result"] = line;
    write_file_atomic((d / "report.json").string(), report.dump(2) + "\n");
    return line;
  } catch (const std::bad_alloc&) {
    line["status"] = "failed", line["message"] = "out of memory", line["error_type"] = "out_of_memory";
  } catch (const std::exception& e) {
    const std::string type = error_type(e);
    const bool refused = (type == std::string("invalid_input") || type == std::string("io_error")) && (input_problem || stage == "selection");
    line["status"] = refused ? "refused" : "failed";
    line["message"] = e.what();
    line["error_type"] = type;
  }
  line["stage"] = stage;
  line["outputs"] = nullptr;
  t["total"] = ms_since(t_all);
  return line;
}

BatchSummary run_batch(const BatchOptions& o) {
  check_options(o);
  const auto t_start = Clock::now();
  std::vector<BatchItem> items = collect_batch_items(o);
  std::erase_if(items, [&](const BatchItem& it) { return !in_shard(it.id, o.shard_index, o.shard_count); });
  BatchSummary summary;
  summary.total = static_cast<int>(items.size());
  const fs::path out(o.out), work = out / ".work", results = out / "results.jsonl";
  std::error_code ec;
  fs::create_directories(work, ec);
  if (ec) throw IoError(o.out + ": cannot create the output folder (" + ec.message() + ")");
  std::set<std::string> mine;
  for (const BatchItem& it : items) mine.insert(it.id);
  // Staging folders of a killed run (<id>.<pid>-<n>) of this shard's ids.
  for (const auto& e : fs::directory_iterator(work, ec)) {
    const std::string name = e.path().filename().string();
    const size_t dot = name.rfind('.');
    if (dot != std::string::npos && mine.count(name.substr(0, dot))) fs::remove_all(e.path(), ec);
  }
  const std::set<std::string> recorded = recorded_ids(results);
  std::vector<const BatchItem*> todo;
  for (const BatchItem& it : items) {
    if (o.resume) {
      if (const auto marker = finished_marker(out / it.id, it.id)) {
        ++summary.skipped;
        if (!recorded.count(it.id)) append_line(results, *marker);  // killed between the marker and the line
        continue;
      }
      if (recorded.count(it.id))
        throw IoError(results.string() + ": has a line for '" + it.id + "' but " + (out / it.id / "done.json").string() +
                      " is missing; remove that line (or the folder) and resume again");
    } else if (recorded.count(it.id) || fs::exists(out / it.id / "done.json")) {
      throw IoError(o.out + ": already holds results of '" + it.id + "' (--resume continues that run; or choose another output folder)");
    }
    todo.push_back(&it);
  }
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  const int jobs = std::max(1, std::min<int>(o.jobs > 0 ? o.jobs : cores, static_cast<int>(std::max<size_t>(todo.size(), 1))));
  const int threads = std::max(1, cores / jobs);
  const pid_t coordinator = ::getpid();

  struct Running {
    const BatchItem* item;
    fs::path staging;
    Clock::time_point start;
    bool timed_out = false;
  };
  std::map<pid_t, Running> running;
  size_t next = 0;
  BatchProgress progress;
  progress.todo = static_cast<int>(todo.size());
  std::cout.flush(), std::cerr.flush();

  auto record = [&](const Running& r, int status) {
    const fs::path final_dir = out / r.item->id;
    nlohmann::json line;
    std::ifstream in(r.staging / "result.json");
    bool have = false;
    if (!r.timed_out && WIFEXITED(status) && WEXITSTATUS(status) == 0 && in) {
      try {
        line = nlohmann::json::parse(in);
        have = line.is_object() && line.value("id", std::string()) == r.item->id;
      } catch (const std::exception&) {
      }
    }
    if (!have) {
      line = base_line(*r.item);
      const std::string last = last_line_of(r.staging / "log.txt");
      if (r.timed_out) {
        line["status"] = "timeout";
        line["message"] = "over the time limit of " + format_double(o.time_limit_s) + " s";
        line["error_type"] = "timeout";
      } else if (WIFSIGNALED(status)) {
        line["message"] = std::string("the worker died of signal ") + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")" +
                          (last.empty() ? "" : ": " + last);
        line["error_type"] = "crash";
      } else {
        line["message"] = "the worker exited with status " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                          (last.empty() ? "" : ": " + last);
        line["error_type"] = "crash";
      }
      line["time_ms"]["total"] = ms_since(r.start);
    }
    fs::remove(r.staging / "result.json", ec);
    fs::remove_all(final_dir, ec);
    if (line["status"] == "ok") {
      fs::rename(r.staging, final_dir, ec);
      if (ec) throw IoError(final_dir.string() + ": cannot move the outputs there (" + ec.message() + ")");
    } else {
      // Keep only the worker's log beside the result: half-written outputs would mislead.
      fs::create_directories(final_dir, ec);
      fs::rename(r.staging / "log.txt", final_dir / "log.txt", ec);
      fs::remove_all(r.staging, ec);
      write_file_atomic((final_dir / "report.json").string(), nlohmann::json{{"result", line}}.dump(2) + "\n");
    }
    write_file_atomic((final_dir / "done.json").string(), line.dump(2) + "\n");  // the finished-marker, last
    append_line(results, line);
    const std::string st = line["status"];
    if (st == "ok") ++summary.ok;
    else if (st == "refused") ++summary.refused;
    else if (st == "timeout") ++summary.timeout;
    else ++summary.failed;
    ++progress.done;
    if (st != "ok") ++progress.failed;
    progress.elapsed_s = std::chrono::duration<double>(Clock::now() - t_start).count();
    progress.result = &line;
    if (o.on_progress) o.on_progress(progress);
  };

  auto spawn = [&](const BatchItem& item) {
    const fs::path staging = work / (item.id + "." + random_suffix());
    fs::create_directories(staging, ec);
    if (ec) throw IoError(staging.string() + ": cannot create (" + ec.message() + ")");
    const pid_t pid = ::fork();
    if (pid < 0) throw IoError(std::string("batch: cannot start a worker (") + std::strerror(errno) + ")");
    if (pid == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a worker never outlives its coordinator
      if (::getppid() != coordinator) ::_exit(1);
      const int log = ::open((staging / "log.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
      if (log >= 0) ::dup2(log, 1), ::dup2(log, 2);
      int code = 0;
      try {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        const nlohmann::json line = process_batch_item(item, o, staging.string());
        write_file_atomic((staging / "result.json").string(), line.dump() + "\n");
      } catch (const std::exception& e) {
        std::fprintf(stderr, "uvbrush batch worker: %s\n", e.what());
        code = 5;
      }
      std::fflush(stdout), std::fflush(stderr);
      ::_exit(code);
    }
    running.emplace(pid, Running{&item, staging, Clock::now()});
  };

  while (next < todo.size() || !running.empty()) {
    while (static_cast<int>(running.size()) < jobs && next < todo.size()) spawn(*todo[next++]);
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid > 0) {
      const auto it = running.find(pid);
      if (it == running.end()) continue;
      const Running r = it->second;
      running.erase(it);
      record(r, status);
      continue;
    }
    if (pid < 0 && errno != EINTR && errno != ECHILD) throw IoError(std::string("batch: waitpid: ") + std::strerror(errno));
    if (o.time_limit_s > 0)
      for (auto& [p, r] : running)
        if (!r.timed_out && std::chrono::duration<double>(Clock::now() - r.start).count() > o.time_limit_s) {
          r.timed_out = true;
          ::kill(p, SIGKILL);
        }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  fs::remove(work, ec);  // only when empty (another shard may still be staging)
  summary.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  return summary;
}

}  // namespace uvbrush::io
