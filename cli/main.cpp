// uvbrush command-line entry: parses the subcommand with CLI11, runs it, and maps exceptions to
// the documented exit codes. All decisions live in the libraries; this only translates.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <iterator>

#include "common.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/process_tuning.h"
#include "uvbrush/version.h"

namespace uvbrush::cli {

GlobalFlags& globals() {
  static GlobalFlags g;
  return g;
}

void progress_line(const std::string& stage, double fraction) {
  const GlobalFlags& g = globals();
  if (g.quiet || g.progress == "none") return;
  if (g.progress == "json") {
    std::cerr << nlohmann::json{{"stage", stage}, {"fraction", fraction}}.dump() << "\n" << std::flush;
    return;
  }
  static const bool tty = ::isatty(2);
  const int pct = static_cast<int>(fraction * 100 + 0.5);
  if (tty) {
    std::cerr << "\r" << stage << " " << pct << "%   " << (fraction >= 1 ? "\n" : "") << std::flush;
  } else if (fraction >= 1) {
    std::cerr << stage << " done\n";
  }
}

void verbose_stages(const std::map<std::string, double>& time_ms) {
  if (!globals().verbose) return;
  for (const auto& [stage, ms] : time_ms) std::cerr << "uvbrush: stage " << stage << " " << ms << " ms\n";
}

Input prepare_input(io::LoadedMesh loaded) {
  Input in{std::move(loaded), {}};
  in.project = std::make_shared<Project>(std::move(in.loaded.mesh), globals().repairs);  // the project keeps the mesh as given
  if (!globals().quiet)
    for (const RepairRecord& r : in.prepared().records) {
      std::cerr << "uvbrush: repaired: " << r.message << "\n";
      if (globals().verbose && !r.where.empty()) {
        std::cerr << "uvbrush:   where (" << (r.kind == "non_manifold_edge" || r.kind == "non_manifold_vertex" ? "vertices" : "faces")
                  << "):";
        for (int id : r.where) std::cerr << " " << id;
        std::cerr << (r.count > static_cast<int>(r.where.size()) ? " ..." : "") << "\n";
      }
    }
  return in;
}

io::MeshAttributes map_attributes(const Input& in, const ParamResult& map, const std::string& input_path, const std::string& output) {
  const io::MeshAttributes& at = in.loaded.attributes;
  if (at.empty()) return {};
  const RepairResult& pr = in.prepared();
  std::vector<int> input_vertex(static_cast<size_t>(map.mesh.n_vertices()), -1);
  for (size_t v = 0; v < pr.vertex_source.size() && v < input_vertex.size(); ++v) input_vertex[v] = pr.vertex_source[v];
  io::MeshAttributes out = io::attributes_for(at, in.project->input(), map.mesh, in.project->input_faces_of_map(&map), input_vertex);
  if (!input_path.empty() && input_path != "-" && !output.empty() && output != "-")
    for (std::string& lib : out.mtllib) {
      namespace fs = std::filesystem;
      const fs::path given(lib);
      std::error_code ec;
      if (given.is_absolute() || lib.find(' ') != std::string::npos) continue;  // absolute, or several files
      const fs::path source = fs::absolute(fs::path(input_path).parent_path() / given, ec);
      if (ec || !fs::exists(source, ec)) continue;
      const fs::path to = fs::absolute(fs::path(output), ec).parent_path();
      const fs::path rel = fs::relative(source, to, ec);
      if (!ec && !rel.empty()) lib = rel.generic_string();
    }
  return out;
}

io::LoadedMesh read_mesh(const std::string& path) {
  if (path != "-" && !globals().format.empty())
    throw InvalidOption("--format " + globals().format + " names the format of a mesh read from stdin ('-'); " + path +
                        "'s format comes from its extension");
  if (path != "-") return io::load_mesh(path);
  const std::string& fmt = globals().format;
  if (fmt.empty()) throw InvalidOption("a mesh read from stdin ('-') needs --format obj|off|ply|stl|glb");
  std::string bytes((std::istreambuf_iterator<char>(std::cin)), std::istreambuf_iterator<char>());
  if (!std::cin.eof() && std::cin.fail()) throw IoError("stdin: read failed");
  return io::load_mesh_bytes(bytes, "stdin." + fmt);
}

void write_output_mesh(const std::string& path, const TriMesh& mesh, const UvMap* uv, const io::MeshAttributes* attributes) {
  if (path != "-") return io::write_mesh(path, mesh, uv, attributes);
  const std::string bytes = io::mesh_bytes(globals().output_format, mesh, uv, attributes, "mesh");
  std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  std::cout.flush();
  if (!std::cout) throw IoError("stdout: write failed");
}

std::ostream& summary_stream(const std::string& output) { return output == "-" ? std::cerr : std::cout; }

void require_one_stdout_use(const std::string& output, bool json) {
  if (output == "-" && json) throw InvalidOption("-o - writes the mesh to stdout: --json cannot go there too");
}

Input load_input(const std::string& path) { return prepare_input(read_mesh(path)); }

void require_not_an_input(const std::string& output, const std::vector<std::string>& inputs, bool force) {
  if (force || output.empty()) return;
  std::error_code ec;
  for (const std::string& in : inputs)
    if (!in.empty() && std::filesystem::equivalent(output, in, ec) && !ec)
      throw IoError(output + ": is the input " + in + "; refusing to overwrite it (--force overwrites)");
}

std::string hint_text(Hint h, const CLI::App& app) {
  bool grids = false;  // `run` sets its remesh sizes with --grids (its --grid is the initial map's boundary)
  for (const CLI::App* sub : app.get_subcommands()) grids = grids || sub->get_option_no_throw("--grids") != nullptr;
  switch (h) {
    case Hint::None: return "";
    case Hint::CircleDomain: return " (try --domain circle)";
    case Hint::AllowInsertion: return " (drop --no-insert to let uvbrush split such edges)";
    case Hint::LargerGrid: return " (use a larger --grid)";
    case Hint::LargerRemeshGrid: return grids ? " (use larger --grids sizes)" : " (use a larger --grid)";
    case Hint::AutoLuBackend: return " (use --lu auto)";
  }
  return "";
}

}  // namespace uvbrush::cli

int main(int argc, char** argv) {
  using namespace uvbrush::cli;
  uvbrush::reexec_with_transparent_huge_pages(argv);
  uvbrush::tune_allocator_for_factorizations();
  uvbrush::io::install_interrupt_cleanup();
  CLI::App app{"uvbrush: user-assisted parameterization of triangle meshes"};
  app.require_subcommand(1);
  app.fallthrough();  // the global flags below may follow the subcommand
  {
    GlobalFlags& g = globals();
    app.add_flag("--quiet,-q", g.quiet, "errors, warnings and the requested output only (no progress, no summary lines)");
    app.add_flag("--verbose", g.verbose, "each repair's first ids, stage timings, progress also with --json");
    app.add_option("--progress", g.progress, "progress on stderr: text (a line per stage), json (one JSON object per step) or none")
        ->check(CLI::IsMember({"text", "json", "none"}))
        ->capture_default_str();
    app.add_option("--format", g.format, "format of a mesh read from stdin ('-' as the input): obj, off, ply, stl or glb")
        ->check(CLI::IsMember({"obj", "off", "ply", "stl", "glb"}));
    app.add_option("--output-format", g.output_format, "format of a mesh written to stdout ('-o -'): obj, glb, gltf or ply")
        ->check(CLI::IsMember({"obj", "glb", "gltf", "ply"}))
        ->capture_default_str();
    app.add_flag_callback("--no-split-nonmanifold", [] { globals().repairs.split_nonmanifold = false; },
                          "refuse non-manifold edges and bow-tie vertices instead of splitting them into manifold fans");
    app.add_flag_callback("--no-reorient", [] { globals().repairs.reorient = false; },
                          "refuse faces whose orientation disagrees with their part's instead of reversing them");
    app.add_flag_callback("--no-drop-degenerate", [] { globals().repairs.drop_degenerate = false; },
                          "refuse zero-area and duplicate faces instead of dropping them");
  }
  app.set_version_flag("--version", std::string("uvbrush ") + uvbrush::version());
  Action action;
  add_info(app, action);
  add_metrics(app, action);
  add_generate(app, action);
  add_cut(app, action);
  add_param(app, action);
  add_assist(app, action);
  add_remesh(app, action);
  add_hausdorff(app, action);
  add_run(app, action);
  add_render(app, action);
  add_demo(app, action);
  add_serve(app, action);
  add_batch(app, action);
  // one example per command at the end of its --help
  const std::pair<const char*, const char*> examples[] = {
      {"info", "uvbrush info scan.ply --json"},
      {"metrics", "uvbrush metrics map.glb --json"},
      {"generate", "uvbrush generate holes --genus 3 -o slab.obj"},
      {"cut", "uvbrush cut fertility.off -o disk.obj"},
      {"param", "uvbrush param asset.glb -o asset_uv.glb        (cat m.off | uvbrush param - --format off -o - > m.obj)"},
      {"assist", "uvbrush assist fandisk.obj --adjust-sharp 30 --adjust-ratio 2 -o assisted.obj"},
      {"remesh", "uvbrush remesh map.obj --grid 65 -o remesh.obj --image gi.exr"},
      {"hausdorff", "uvbrush hausdorff input.obj remesh.obj --json"},
      {"run", "uvbrush run fandisk.obj --adjust-sharp 30 --out fandisk_run"},
      {"render", "uvbrush render map.obj -o pictures/fandisk"},
      {"demo", "uvbrush demo --out demo"},
      {"serve", "uvbrush serve --port 8080"},
      {"batch", "uvbrush batch meshes/ --out images --jobs 2 --grid 129"},
  };
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    for (const auto& [name, example] : examples)
      if (sub->get_name() == name) sub->footer(std::string("\nExample:\n  ") + example + "\n");
  // A first word that is no command (a typo, a mesh path without its command): CLI11 would only say
  // that a subcommand is required.
  if (argc > 1 && argv[1][0] != '-') {
    std::string commands;
    bool known = false;
    for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
      known = known || sub->check_name(argv[1]);
      commands += (commands.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::cerr << "uvbrush: unknown command '" << argv[1] << "' (commands: " << commands << "; see --help)\n";
      return kUsage;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "uvbrush: " << e.what() << " (see --help)\n";
    return kUsage;
  }
  try {
    return action ? action() : kUsage;
  } catch (const uvbrush::InvalidOption& e) {
    // Core names the option's field ("adjust_ratio: ..."); the CLI adds the flag that sets it.
    std::string flag;
    if (const std::string w = e.what(); w.find(':') != std::string::npos) {
      std::string field = w.substr(0, w.find(':'));
      std::replace(field.begin(), field.end(), '_', '-');
      if (field.find_first_of(" '") == std::string::npos)
        for (const CLI::App* sub : app.get_subcommands())
          if (sub->get_option_no_throw("--" + field)) flag = "--" + field;
    }
    std::cerr << "uvbrush: " << e.what() << (flag.empty() ? "" : " (flag " + flag + ")") << " (see --help)\n";
    return kUsage;
  } catch (const uvbrush::InvalidInput& e) {
    std::cerr << "uvbrush: invalid input: " << e.what() << hint_text(e.hint, app) << "\n";
    return kInvalidInput;
  } catch (const uvbrush::IoError& e) {
    std::cerr << "uvbrush: " << e.what() << "\n";
    return kIoError;
  } catch (const uvbrush::SolverFailure& e) {
    std::cerr << "uvbrush: solver failure: " << e.what() << hint_text(e.hint, app) << "\n";
    return kFailure;
  } catch (const std::bad_alloc&) {
    std::cerr << "uvbrush: out of memory\n";
    return kFailure;
  } catch (const std::exception& e) {
    std::cerr << "uvbrush: error: " << e.what() << "\n";
    return kFailure;
  }
}
