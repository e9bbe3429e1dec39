#pragma once

#include "uvbrush/assist/reparam.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/pipeline/project.h"

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

namespace uvbrush::io {

/// One mesh of a batch: a unique id (the name of its output folder), the mesh file and an
/// optional selection file (`{"adjust": [...], "fixed": [...], ...}`, as `uvbrush assist` takes).
struct BatchItem {
  std::string id;
  std::string mesh;
  std::string selection;  ///< empty: no selection (the initial map only)
  nlohmann::json meta = nullptr;  ///< a manifest line's "meta" object, copied into the result line
};

/// What run_batch() reports after each mesh it records.
struct BatchProgress {
  int done = 0;     ///< meshes finished in this run
  int todo = 0;     ///< meshes this run processes (its shard, less those a resume skips)
  int failed = 0;   ///< of `done`, those not "ok"
  double elapsed_s = 0;
  const nlohmann::json* result = nullptr;  ///< the result line just recorded
};

/// Settings of a batch: every default is written here, every range in check_options().
struct BatchOptions {
  std::vector<std::string> inputs;  ///< mesh files, folders (searched recursively by extension) and manifests (.jsonl)
  std::vector<std::string> manifests;  ///< manifests whatever their extension
  std::string out;                  ///< output folder (created)
  int jobs = 0;                     ///< meshes processed at once, each in its own worker process; 0 = one per core
  int grid = RemeshOptions{}.grid;  ///< n of the n x n geometry images (each map is quantised for it)
  std::string selection_dir;        ///< optional: <selection_dir>/<id>.json is the selection of mesh <id>
  bool resume = false;              ///< skip meshes a finished-marker says are done
  bool retry_failed = false;        ///< with resume: run again the meshes recorded "failed" or "timeout"
  int shard_index = 0;              ///< process the shard_index-th of shard_count deterministic slices
  int shard_count = 1;
  double time_limit_s = 0;          ///< per mesh, wall clock; 0 = none. A mesh over it is killed: "timeout"
  int max_faces = kDefaultMaxFaces; ///< a mesh with more faces is refused
  std::string format = "obj";       ///< the map file's format: obj, glb, gltf or ply
  bool npy = false;                 ///< also write the geometry images as .npy
  bool evaluate = true;             ///< Metro distance between each mesh and its remesh
  ParamOptions map = {};            ///< the initial map (`grid` is replaced by the batch grid)
  AssistOptions assist = {};        ///< the assisted map, for meshes with a selection
  /// Called in the coordinating process after each recorded mesh. Optional.
  std::function<void(const BatchProgress&)> on_progress = {};
};

/// Ranges of BatchOptions; throws InvalidOption naming the field.
void check_options(const BatchOptions& o);

/// Mesh extensions a folder input is searched for.
const std::vector<std::string>& batch_mesh_extensions();

/// Every item of the inputs, sorted by id; a file reached twice (a folder and a file in it, two
/// spellings) is one item. Ids: a manifest's "id", else the file's path relative to the folder
/// input (or the file name of a file input) without extension, "/" -> "__"; ASCII other than
/// [A-Za-z0-9._-] and control characters -> "_" (UTF-8 is kept); an id that starts with "." or is
/// "results.jsonl" gets a "_" in front; one longer than 200 bytes is cut to 183 plus "-" and a
/// 16-digit hash. Ids that collide get their extension appended ("chair_obj", "chair_off"), then
/// their input folder's name in front. Folders are searched recursively through symbolic links
/// (64 levels at most), skipping hidden folders and the output folder. The selection of an item:
/// the manifest's "selection", else <selection_dir>/<id>.json when it exists. Throws IoError for a
/// missing input or selection folder, a malformed manifest line (naming it) or ids that still
/// collide, InvalidInput when there is no mesh at all.
std::vector<BatchItem> collect_batch_items(const BatchOptions& o);

/// Whether `id` is in shard `index` of `count`: FNV-1a 64 of the id, modulo `count`. Depends only
/// on the id, so hosts that see the dataset in another order (or partly) still agree.
bool in_shard(const std::string& id, int index, int count);

/// One mesh, in this process: load -> repair/validate -> map (and assist when a selection is
/// given) -> remesh -> files in `dir` (the map, geometry_image.exr, normals.exr, optionally .npy,
/// report.json). Never throws: the returned result line says "ok", "refused" (the input cannot be
/// mapped: unreadable, too large, several components, a bad selection...) or "failed" (a solver
/// failure, an error writing), with the message and the stage it stopped at.
nlohmann::json process_batch_item(const BatchItem& item, const BatchOptions& o, const std::string& dir);

/// The settings a finished-marker records and a resumed run must match: grid, format, npy,
/// evaluate, max_faces and the map and assist options.
nlohmann::json batch_settings(const BatchOptions& o);

/// What run_batch() did.
struct BatchSummary {
  int total = 0;    ///< items in this shard
  int skipped = 0;  ///< finished by an earlier run (resume)
  int ok = 0, refused = 0, failed = 0, timeout = 0;
  double seconds = 0;
};

/// Runs the items of this shard, `jobs` worker processes at a time (a crash, a runaway or a
/// SIGKILL of one mesh never stops the others; a worker dies with its coordinator). Each mesh's
/// files are written in a staging folder and moved to <out>/<id>/ when complete; then
/// <out>/<id>/done.json (the finished-marker, written last, with the settings it was made with)
/// and one line appended to <out>/results.jsonl (one write under an fcntl lock, flushed to disk;
/// shards may share the folder, also over NFS). A second run of the same shard into the same
/// folder is refused while the first runs. With `resume`, meshes whose marker is complete are
/// skipped (their line appended if a kill came between the two); a marker made with other
/// settings (grid, format, npy, evaluation, map or assist options) is refused, naming the mesh and
/// the setting; meshes with a line but no marker (a deleted folder) run again and lose their old
/// line; with `retry_failed`, so do those recorded "failed" or "timeout". Without `resume`, a
/// folder that already holds results for an item is refused, so results.jsonl keeps exactly one
/// line per mesh. Throws IoError / InvalidOption before any work.
/// Workers are fork()ed: call it from a process that has not started threads of its own (the CLI
/// does; a threaded host, e.g. Python with TBB already used, should run `uvbrush batch` instead).
BatchSummary run_batch(const BatchOptions& o);

}  // namespace uvbrush::io
