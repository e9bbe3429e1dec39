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

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string sanitize_id(std::string s) {
  for (size_t at = s.find('/'); at != std::string::npos; at = s.find('/', at + 2)) s.replace(at, 1, "__");
  for (char& c : s) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u >= 0x80) continue;  // UTF-8: file systems take it
    if (!(std::isalnum(u) || c == '.' || c == '_' || c == '-')) c = '_';
  }
  // Never a hidden or empty folder name, nor the results file's.
  if (s.empty() || s[0] == '.' || s == "results.jsonl") s = "_" + s;
  if (s.size() > 200) {  // NAME_MAX is 255 bytes; staging adds a suffix
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(s)));
    size_t cut = 183;
    while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // not inside a UTF-8 character
    s = s.substr(0, cut) + "-" + hex;
  }
  return s;
}

bool is_mesh_file(const fs::path& p) {
  const std::string ext = mesh_format_of(p.string());
  const auto& exts = batch_mesh_extensions();
  return std::find(exts.begin(), exts.end(), ext) != exts.end();
}

struct Candidate {
  std::string id, mesh, selection, ext, folder;  ///< folder: the name of the folder input it came from
  nlohmann::json meta = nullptr;
  bool explicit_id = false;
};

void read_manifest(const std::string& path, std::vector<Candidate>& out) {
  // A regular file or a pipe (`--manifest <(jq ...)`); a device (/dev/zero never ends) is refused,
  // and a line is at most 1 MiB (a pipe of NULs would otherwise be read until memory runs out).
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::exists(st) && !fs::is_regular_file(st) && !fs::is_fifo(st))
    throw IoError(path + ": not a regular file or a pipe: a manifest is a JSON Lines file");
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open the manifest");
  const fs::path base = fs::path(path).parent_path();
  constexpr std::size_t kMaxLine = std::size_t(1) << 20;
  std::string line;
  for (int no = 1;; ++no) {
    line.clear();
    bool more = false;
    for (int ch; (ch = in.get()) != EOF;) {
      more = true;
      if (ch == '\n') break;
      if (line.size() >= kMaxLine) throw IoError(path + ":" + std::to_string(no) + ": line longer than 1 MiB");
      line += static_cast<char>(ch);
    }
    if (!more) break;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json j;
    try {
      j = parse_json_limited(line, path + ":" + std::to_string(no));  // depth-limited: meta is echoed
    } catch (const IoError& e) {
      throw IoError(std::string(e.what()).find("deeper") != std::string::npos ? e.what() : path + ":" + std::to_string(no) + ": not a JSON object");
    }
    if (!j.is_object() || !j.contains("mesh") || !j["mesh"].is_string())
      throw IoError(path + ":" + std::to_string(no) + ": needs {\"mesh\": path, \"selection\": path?, \"id\": name?}");
    for (const auto& [k, v] : j.items())
      if (k != "mesh" && k != "selection" && k != "id" && k != "meta")
        throw IoError(path + ":" + std::to_string(no) + ": unknown key \"" + k + "\" (keys: mesh, selection, id, meta)");
    Candidate c;
    if (j.contains("meta")) {
      if (!j["meta"].is_object()) throw IoError(path + ":" + std::to_string(no) + ": \"meta\" must be an object");
      c.meta = j["meta"];
    }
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

/// An fcntl (POSIX record) lock on a file, which NFS carries too; released on destruction.
class FileLock {
 public:
  /// Blocks until the lock is held (`wait`), or returns with held() false when another process has it.
  FileLock(const fs::path& path, bool wait) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd_ < 0) throw IoError(path.string() + ": cannot open the lock file (" + std::strerror(errno) + ")");
    struct flock fl {};
    fl.l_type = F_WRLCK;
    fl.l_whence = SEEK_SET;
    int rc;
    // Open-file-description locks: two runs in one process exclude each other too, and closing
    // another descriptor of the file does not drop them.
    do rc = ::fcntl(fd_, wait ? F_OFD_SETLKW : F_OFD_SETLK, &fl);
    while (rc != 0 && errno == EINTR);
    held_ = rc == 0;
    if (!held_ && (wait || (errno != EAGAIN && errno != EACCES))) {
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      throw IoError(path.string() + ": cannot lock (" + std::strerror(err) + "; a file system without locks?)");
    }
  }
  ~FileLock() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the lock
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  bool held() const { return held_; }

 private:
  int fd_ = -1;
  bool held_ = false;
};

/// Appends one line with a single write() under the results lock, and flushes it to disk.
void append_line(const fs::path& path, const nlohmann::json& j) {
  const std::string s = j.dump() + "\n";
  FileLock lock(path.parent_path() / ".results.lock", true);
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) throw IoError(path.string() + ": cannot open (" + std::strerror(errno) + ")");
  const ssize_t n = ::write(fd, s.data(), s.size());
  const int err = errno;
  ::fdatasync(fd);
  ::close(fd);
  if (n != static_cast<ssize_t>(s.size())) throw IoError(path.string() + ": cannot append (" + std::strerror(err) + ")");
}

/// Under the results lock: drops the lines of `drop` and every line that does not parse (a
/// fragment a crash of the machine left), atomically. Returns the ids that keep a line.
std::set<std::string> rewrite_results(const fs::path& results, const std::set<std::string>& drop) {
  FileLock lock(results.parent_path() / ".results.lock", true);
  std::set<std::string> ids;
  std::ifstream in(results, std::ios::binary);
  if (!in) return ids;
  std::ostringstream all;
  all << in.rdbuf();
  const std::string text = all.str();
  std::string kept;
  bool changed = !text.empty() && text.back() != '\n';  // a fragment at the end
  for (size_t at = 0; at < text.size();) {
    size_t nl = text.find('\n', at);
    const bool complete = nl != std::string::npos;
    if (!complete) nl = text.size();
    const std::string line = text.substr(at, nl - at);
    at = nl + 1;
    std::string id;
    try {
      const nlohmann::json j = parse_json_limited(line, "results.jsonl");
      if (complete && j.is_object() && j.contains("id") && j["id"].is_string()) id = j["id"].get<std::string>();
    } catch (const std::exception&) {
    }
    if (!id.empty() && !drop.count(id)) {
      ids.insert(id);
      kept += line + "\n";
    } else {
      changed = true;
    }
  }
  if (changed) write_file_atomic(results.string(), kept);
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
  j["meta"] = item.meta;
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

std::string staging_suffix() {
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
  if (std::find(fmts.begin(), fmts.end(), o.format) == fmts.end()) {
    std::string list;
    for (const std::string& f : fmts) list += (list.empty() ? "" : ", ") + f;
    throw InvalidOption("format '" + o.format + "' is not one of " + list);
  }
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
  std::error_code ec;
  const fs::path out_dir = o.out.empty() ? fs::path() : fs::weakly_canonical(o.out, ec);
  if (!o.selection_dir.empty() && !fs::is_directory(o.selection_dir, ec))
    throw IoError(o.selection_dir + ": the selection folder does not exist");
  auto add_file = [&](const std::string& in) {
    Candidate c;
    c.mesh = fs::path(in).lexically_normal().string();
    c.ext = mesh_format_of(c.mesh);
    c.id = sanitize_id(fs::path(in).stem().string());
    cands.push_back(std::move(c));
  };
  for (const std::string& in : o.manifests) read_manifest(in, cands);
  for (const std::string& in : o.inputs) {
    if (!fs::exists(fs::symlink_status(in, ec))) throw IoError(in + ": no such file or folder");
    if (fs::is_directory(in, ec)) {
      const fs::path root = fs::path(in).lexically_normal();
      std::vector<fs::path> files;
      auto it = fs::recursive_directory_iterator(
          in, fs::directory_options::skip_permission_denied | fs::directory_options::follow_directory_symlink, ec);
      if (ec) throw IoError(in + ": cannot list (" + ec.message() + ")");
      for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) throw IoError(in + ": cannot list (" + ec.message() + ")");
        const fs::path& p = it->path();
        std::error_code e2;
        if (it->is_directory(e2)) {
          // Hidden folders, the output folder (a resumed run must not read its own maps) and loops.
          if (p.filename().string().starts_with(".") || it.depth() >= 64 ||
              (!out_dir.empty() && fs::weakly_canonical(p, e2) == out_dir))
            it.disable_recursion_pending();
          continue;
        }
        // Dangling links are kept: they are recorded as refused ("file not found"), not lost.
        if (is_mesh_file(p) && (it->is_regular_file(e2) || it->is_symlink(e2))) files.push_back(p);
      }
      std::sort(files.begin(), files.end());
      for (const fs::path& f : files) {
        Candidate c;
        c.mesh = f.lexically_normal().string();
        c.ext = mesh_format_of(c.mesh);
        c.folder = root.filename().empty() ? root.parent_path().filename().string() : root.filename().string();
        c.id = sanitize_id(f.lexically_normal().lexically_relative(root).replace_extension().generic_string());
        cands.push_back(std::move(c));
      }
    } else if (mesh_format_of(in) == "jsonl") {
      read_manifest(in, cands);
    } else if (is_mesh_file(in)) {
      add_file(in);
    } else {
      throw IoError(in + ": neither a mesh file (." + [] {
        std::string list;
        for (const std::string& e : batch_mesh_extensions()) list += (list.empty() ? "" : ", .") + e;
        return list;
      }() + "), a folder nor a manifest (.jsonl; --manifest takes any name)");
    }
  }
  if (cands.empty()) throw InvalidInput("batch: the inputs hold no mesh file");
  // A file reached twice (a folder and a file in it, two spellings of one path) is one item; the
  // first one listed keeps its id.
  {
    std::set<std::string> files;
    std::vector<Candidate> unique;
    for (Candidate& c : cands) {
      std::error_code e2;
      const fs::path canon = fs::weakly_canonical(c.mesh, e2);
      if (files.insert((e2 ? fs::path(c.mesh) : canon).string() + "\n" + c.selection).second) unique.push_back(std::move(c));
    }
    cands = std::move(unique);
  }
  // Collisions: the extension, then the input folder's name, tell them apart.
  auto disambiguate = [&](auto tag) {
    std::map<std::string, int> count;
    for (const Candidate& c : cands) ++count[c.id];
    for (Candidate& c : cands)
      if (count[c.id] > 1 && !c.explicit_id) c.id = tag(c);
  };
  disambiguate([](const Candidate& c) { return sanitize_id(c.id + "_" + c.ext); });
  disambiguate([](const Candidate& c) { return c.folder.empty() ? c.id : sanitize_id(c.folder + "__" + c.id); });
  {
    // Still equal (`a b.obj` and `a_b.obj`): _2, _3, ... in path order, so the run goes on.
    std::stable_sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) { return a.mesh < b.mesh; });
    std::map<std::string, int> seen_times;
    std::set<std::string> taken;
    for (const Candidate& c : cands) taken.insert(c.id);
    for (Candidate& c : cands) {
      if (c.explicit_id || ++seen_times[c.id] == 1) continue;
      std::string id;
      for (int k = seen_times[c.id]; taken.count(id = sanitize_id(c.id + "_" + std::to_string(k))); ++k) {
      }
      taken.insert(id);
      c.id = id;
    }
  }
  std::map<std::string, const Candidate*> seen;
  std::vector<BatchItem> items;
  for (const Candidate& c : cands) {
    const auto [it, fresh] = seen.emplace(c.id, &c);
    if (!fresh)
      throw IoError("batch: " + it->second->mesh + " and " + c.mesh + " both get the id '" + c.id + "'" +
                    (c.explicit_id && it->second->explicit_id ? " (the manifest gives it twice)" : " (give them ids in a manifest)"));
  }
  for (const Candidate& c : cands) {
    BatchItem item{c.id, c.mesh, c.selection, c.meta};
    if (item.selection.empty() && !o.selection_dir.empty()) {
      const fs::path sel = fs::path(o.selection_dir) / (c.id + ".json");
      std::error_code e2;
      if (fs::exists(sel, e2)) item.selection = sel.string();
    }
    items.push_back(std::move(item));
  }
  std::sort(items.begin(), items.end(), [](const BatchItem& a, const BatchItem& b) { return a.id < b.id; });
  return items;
}

bool in_shard(const std::string& id, int index, int count) {
  return static_cast<int>(fnv1a(id) % static_cast<std::uint64_t>(count)) == index;
}

nlohmann::json batch_settings(const BatchOptions& o) {
  ParamOptions m = o.map;
  m.grid = o.grid;
  m.on_progress = {};
  m.stretch.on_round = {};
  return {{"uvbrush_version", version()}, {"grid", o.grid}, {"format", o.format}, {"npy", o.npy}, {"evaluate", o.evaluate}, {"max_faces", o.max_faces},
          {"map", to_json(m)}, {"assist", to_json(o.assist)}};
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
    if (in.mesh.n_vertices() > 0 && in.mesh.V.cwiseAbs().maxCoeff() > 1e37)  // the EXR and .npy files are float32
      throw InvalidInput("coordinates up to " + format_double(in.mesh.V.cwiseAbs().maxCoeff()) +
                         ": beyond what the float32 geometry image holds (scale the mesh)");
    t["load"] = ms_since(t0);
    stage = "prepare", t0 = Clock::now();
    Project project(std::move(in.mesh));
    line["repairs"] = project.prepared().repairs;
    if (project.parts() > 1)  // a geometry image is one part's (refused before the work)
      throw InvalidInput("mesh has " + std::to_string(project.parts()) +
                         " connected components: a geometry image is made of one part (split the mesh)");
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
  if (ec) throw IoError(o.out + ": cannot create the output folder there (" + ec.message() + ")");
  // One run per shard and folder at a time (a Slurm requeue, a shard started twice).
  const std::string shard_name = std::to_string(o.shard_index) + "-of-" + std::to_string(o.shard_count);
  {
    // Every run into a folder slices it into the same K shards (else two runs could own one mesh).
    const fs::path kfile = out / ".shards";
    const int fd = ::open(kfile.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      const std::string k = std::to_string(o.shard_count) + "\n";
      const bool ok = ::write(fd, k.data(), k.size()) == static_cast<ssize_t>(k.size());
      ::close(fd);
      if (!ok) throw IoError(kfile.string() + ": cannot write");
    } else {
      std::ifstream in(kfile);
      int k = 0;
      if (!(in >> k)) throw IoError(kfile.string() + ": unreadable (it records the shard count of the folder)");
      if (k != o.shard_count)
        throw IoError(o.out + ": was sliced into " + std::to_string(k) + (k == 1 ? " shard" : " shards") + "; --shard I/" + std::to_string(o.shard_count) +
                      " would give meshes to two runs");
    }
  }
  const FileLock shard_lock(out / (".shard-" + shard_name + ".lock"), false);
  if (!shard_lock.held())
    throw IoError(o.out + ": another uvbrush batch is running shard " + std::to_string(o.shard_index) + "/" +
                  std::to_string(o.shard_count) + " into this folder");
  std::set<std::string> mine;
  for (const BatchItem& it : items) mine.insert(it.id);
  // Staging folders of a killed run (<id>.<pid>-<n>) of this shard's ids.
  for (const auto& e : fs::directory_iterator(work, ec)) {
    const std::string name = e.path().filename().string();
    const size_t dot = name.rfind('.');
    if (dot != std::string::npos && mine.count(name.substr(0, dot))) fs::remove_all(e.path(), ec);
  }
  // What earlier runs left: a complete marker made with these settings is done; a line without
  // its marker (a deleted folder), or with --retry-failed a failed / timed-out one, runs again.
  const nlohmann::json settings = batch_settings(o);
  std::vector<const BatchItem*> todo;
  std::vector<nlohmann::json> skipped_lines;
  std::set<std::string> redo;
  for (const BatchItem& it : items) {
    const auto marker = finished_marker(out / it.id, it.id);
    if (marker) {
      if (!o.resume)
        throw IoError(o.out + ": already holds results of '" + it.id + "' (--resume continues that run; or choose another output folder)");
      const nlohmann::json made = marker->value("settings", nlohmann::json());
      if (made != settings) {
        std::string what = "other settings";
        if (made.is_object())
          for (const auto& [k, v] : settings.items())
            if (!made.contains(k) || made[k] != v) {
              what = k + " " + (made.contains(k) ? made[k].dump() : std::string("unknown")) + " (now " + v.dump() + ")";
              break;
            }
        throw IoError(o.out + ": '" + it.id + "' was made with " + what + "; resume with the same settings or choose another output folder");
      }
      const std::string st = marker->value("status", std::string());
      if (!(o.retry_failed && (st == "failed" || st == "timeout"))) {
        nlohmann::json line = *marker;
        line.erase("settings");
        skipped_lines.push_back(std::move(line));
        ++summary.skipped;
        continue;
      }
    }
    redo.insert(it.id);
    todo.push_back(&it);
  }
  const std::set<std::string> recorded = rewrite_results(results, o.resume ? redo : std::set<std::string>{});
  for (const nlohmann::json& line : skipped_lines)
    if (!recorded.count(line["id"].get<std::string>())) append_line(results, line);  // killed between marker and line
  if (!o.resume)
    for (const BatchItem* it : todo)
      if (recorded.count(it->id)) throw IoError(o.out + ": already holds results of '" + it->id + "' (--resume continues that run)");

  const int cores = std::max(1u, std::thread::hardware_concurrency());
  const int jobs = std::max(1, std::min<int>(o.jobs > 0 ? o.jobs : cores, static_cast<int>(std::max<size_t>(todo.size(), 1))));
  const int threads = std::max(1, cores / jobs);
  const pid_t coordinator = ::getpid();
  // Workers must be waited for: a caller that ignores SIGCHLD would have them reaped unseen.
  struct sigaction dfl {}, old_chld {};
  dfl.sa_handler = SIG_DFL;
  ::sigemptyset(&dfl.sa_mask);
  ::sigaction(SIGCHLD, &dfl, &old_chld);

  struct Running {
    const BatchItem* item;
    fs::path staging;
    Clock::time_point start;
    bool timed_out = false;
  };
  std::map<pid_t, Running> running;
  // On any error below, no worker is left behind.
  struct Reaper {
    std::map<pid_t, Running>& running;
    struct sigaction old;
    ~Reaper() {
      for (const auto& [pid, r] : running) ::kill(pid, SIGKILL);
      for (const auto& [pid, r] : running) ::waitpid(pid, nullptr, 0);
      ::sigaction(SIGCHLD, &old, nullptr);
    }
  } reaper{running, old_chld};
  size_t next = 0;
  BatchProgress progress;
  progress.todo = static_cast<int>(todo.size());
  std::cout.flush(), std::cerr.flush();

  auto record = [&](const Running& r, int status) {
    const fs::path final_dir = out / r.item->id;
    nlohmann::json line;
    bool have = false;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {  // a worker that finished just as its time ran out counts
      std::ifstream in(r.staging / "result.json");
      try {
        if (in) line = nlohmann::json::parse(in);
        have = line.is_object() && line.value("id", std::string()) == r.item->id;
      } catch (const std::exception&) {
      }
    }
    if (!have) {
      line = base_line(*r.item);
      line["stage"] = "worker";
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
    nlohmann::json marker = line;
    marker["settings"] = settings;
    write_file_atomic((final_dir / "done.json").string(), marker.dump(2) + "\n");  // the finished-marker, last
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
    const fs::path staging = work / (item.id + "." + staging_suffix());
    fs::create_directories(staging, ec);
    if (ec) throw IoError(staging.string() + ": cannot create (" + ec.message() + ")");
    const pid_t pid = ::fork();
    if (pid < 0) throw IoError(std::string("batch: cannot start a worker (") + std::strerror(errno) + ")");
    if (pid == 0) {
      int code = 0;
      try {
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a worker never outlives its coordinator
        if (::getppid() != coordinator) ::_exit(1);
        ::sigaction(SIGCHLD, &old_chld, nullptr);
        const int log = ::open((staging / "log.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
        if (log >= 0) ::dup2(log, 1), ::dup2(log, 2);
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        const nlohmann::json line = process_batch_item(item, o, staging.string());
        write_file_atomic((staging / "result.json").string(), line.dump() + "\n");
      } catch (const std::exception& e) {
        std::fprintf(stderr, "uvbrush batch worker: %s\n", e.what());
        code = 5;
      } catch (...) {
        std::fprintf(stderr, "uvbrush batch worker: unknown exception\n");
        code = 5;
      }
      std::fflush(stdout), std::fflush(stderr);
      ::_exit(code);
    }
    running.emplace(pid, Running{&item, staging, Clock::now()});
  };

  while (next < todo.size() || !running.empty()) {
    while (static_cast<int>(running.size()) < jobs && next < todo.size()) spawn(*todo[next++]);
    bool reaped = false;
    for (auto it = running.begin(); it != running.end();) {
      int status = 0;
      const pid_t pid = ::waitpid(it->first, &status, WNOHANG);
      if (pid == 0 || (pid < 0 && errno == EINTR)) {
        ++it;
        continue;
      }
      if (pid < 0) throw IoError(std::string("batch: lost a worker (waitpid: ") + std::strerror(errno) + ")");
      const Running r = it->second;
      it = running.erase(it);
      record(r, status);
      reaped = true;
    }
    if (reaped) continue;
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
