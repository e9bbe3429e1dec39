#pragma once

#include <CLI/CLI.hpp>

#include "uvbrush/assist/reparam.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/version.h"
#include <nlohmann/json.hpp>

#include <cctype>
#include <filesystem>
#include <functional>
#include <memory>
#include <sstream>
#include <iostream>
#include <map>
#include <string>

namespace uvbrush::cli {

/// Documented exit codes (README "Exit codes").
enum ExitCode : int { kOk = 0, kUsage = 2, kInvalidInput = 3, kIoError = 4, kFailure = 5 };

/// The action chosen by the parsed subcommand; returns the exit code.
using Action = std::function<int()>;

/// Each subcommand registers itself and stores its action in `action` when selected.
void add_info(CLI::App& app, Action& action);
void add_metrics(CLI::App& app, Action& action);
void add_generate(CLI::App& app, Action& action);
void add_param(CLI::App& app, Action& action);
void add_cut(CLI::App& app, Action& action);
void add_assist(CLI::App& app, Action& action);
void add_remesh(CLI::App& app, Action& action);
void add_hausdorff(CLI::App& app, Action& action);
void add_run(CLI::App& app, Action& action);
void add_render(CLI::App& app, Action& action);
nlohmann::json hausdorff_json(const ::uvbrush::HausdorffResult& r);
void add_demo(CLI::App& app, Action& action);
void add_serve(CLI::App& app, Action& action);
void add_batch(CLI::App& app, Action& action);

/// Options of the whole command line (given before or after the subcommand).
struct GlobalFlags {
  RepairOptions repairs;          ///< --no-split-nonmanifold, --no-drop-degenerate
  bool quiet = false;             ///< --quiet: errors, warnings and requested output only
  bool verbose = false;           ///< --verbose: repairs in full, stage timings, progress also with --json
  std::string progress = "text";  ///< --progress text|json|none
  std::string format;             ///< --format: of a mesh read from stdin (`-`)
  std::string output_format = "obj";  ///< --output-format: of a mesh written to stdout (`-o -`)
};
GlobalFlags& globals();
/// Whether a command that prints JSON on stdout also reports progress on stderr.
inline bool progress_with_json() { return globals().progress == "json" || globals().verbose; }

/// A mesh file as loaded and its Project (repairs said on stderr).
struct Input {
  io::LoadedMesh loaded;
  std::shared_ptr<Project> project;
  const RepairResult& prepared() const { return project->prepared(); }
};

/// The input's normals, objects, groups and materials for a map's mesh (written with the map).
/// `output` names where it goes: a relative `mtllib` that exists beside the input is rewritten
/// relative to the output's folder (a map written elsewhere still finds its materials).
io::MeshAttributes map_attributes(const Input& in, const ParamResult& map, const std::string& input_path = "",
                                  const std::string& output = "");

/// The flags of `param` (also taken by `run` and `assist` for their initial map), bound to a
/// ParamOptions whose defaults they show; enumerations come as names.
struct ParamFlags {
  ParamOptions options;
  std::string domain, method, start, lu, deprecated_solver, initial_cut;
  bool no_damping = false, no_insert = false, augment = false, no_augment = false;
  /// The options the flags give; throws InvalidOption on a bad value.
  ParamOptions resolve() const;

 private:
  ParamOptions resolve_unchecked() const;
};
void add_param_flags(CLI::App* cmd, ParamFlags& flags);

/// The assist flags (`assist`, and `run` / `demo` for both solvers), bound to an AssistOptions.
struct AssistFlags {
  AssistOptions options;
  std::string solver, direction;
  AssistOptions resolve() const;
};
void add_assist_flags(CLI::App* cmd, AssistFlags& flags);
Input load_input(const std::string& path);
/// A mesh file, or stdin when `path` is "-" (its format from --format).
io::LoadedMesh read_mesh(const std::string& path);
/// Writes a mesh to `path` by its extension, or to stdout when `path` is "-" (--output-format).
void write_output_mesh(const std::string& path, const TriMesh& mesh, const UvMap* uv = nullptr,
                       const io::MeshAttributes* attributes = nullptr);
/// Where a command's human-readable summary goes: stderr when the mesh itself goes to stdout.
std::ostream& summary_stream(const std::string& output);
/// Throws InvalidOption when a mesh and --json would both go to stdout.
void require_one_stdout_use(const std::string& output, bool json);
/// The same for a mesh already in memory (generated shapes).
Input prepare_input(io::LoadedMesh loaded);

/// Throws IoError when `output` is one of `inputs` (the same file, through links too) and `force`
/// is off: `cut X -o X` must not silently overwrite the input.
void require_not_an_input(const std::string& output, const std::vector<std::string>& inputs, bool force);

/// The CLI's wording of a core error hint: the flag that helps (empty for Hint::None).
std::string hint_text(Hint h);

/// Throws InvalidInput unless `in` has UV coordinates on every face (OBJ vt, glTF TEXCOORD_0,
/// PLY s t / u v; STL and OFF carry none).
inline void require_uv(const io::LoadedMesh& in, const std::string& path) {
  if (in.uv) return;
  if (in.format == "stl" || in.format == "off")
    throw InvalidInput(path + ": " + in.format + " files carry no UV coordinates; write the map as .obj, .glb, .gltf or .ply");
  throw InvalidInput(path + ": has no UV coordinates on every face (OBJ vt and f v/vt, glTF TEXCOORD_0, PLY s t)");
}

/// A double as a stream prints it (6 significant digits).
inline std::string short_double(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

/// CLI::Range for doubles that also refuses nan (CLI11's Range compares, and nan compares false).
inline CLI::Validator finite_range(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        double x = 0;
        try {
          size_t used = 0;
          x = std::stod(text, &used);
          if (used != text.size()) return "not a number: " + text;
        } catch (const std::exception&) {
          return "not a number: " + text;
        }
        if (!(x >= lo && x <= hi)) return "Value " + text + " not in range " + short_double(lo) + " to " + short_double(hi);
        return {};
      },
      "FLOAT in [" + short_double(lo) + " - " + short_double(hi) + "]");
}

/// Prints one JSON object on stdout (and nothing else there).
/// Objects carry "uvbrush_version".
inline void print_json(nlohmann::json j) {
  if (j.is_object() && !j.contains("uvbrush_version")) j["uvbrush_version"] = version();
  std::cout << j.dump(2) << "\n";
}

/// A progress line on stderr that rewrites itself when stderr is a terminal (one "stage done"
/// line otherwise); with --progress json one JSON object per call ({"stage", "fraction"}); nothing
/// with --quiet or --progress none.
void progress_line(const std::string& stage, double fraction);
/// Stage timings on stderr with --verbose.
void verbose_stages(const std::map<std::string, double>& time_ms);

}  // namespace uvbrush::cli
