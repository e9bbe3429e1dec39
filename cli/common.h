#pragma once

#include <CLI/CLI.hpp>

#include "uvbrush/assist/reparam.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include <nlohmann/json.hpp>

#include <functional>
#include <iostream>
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
nlohmann::json region_json(const ::uvbrush::RegionReport& r);
nlohmann::json hausdorff_json(const ::uvbrush::HausdorffResult& r);
void add_demo(CLI::App& app, Action& action);
void add_serve(CLI::App& app, Action& action);

/// A mesh file as loaded plus the mesh prepared for the pipeline (repairs said on stderr).
struct Input {
  io::LoadedMesh loaded;
  RepairResult prepared;
};
Input load_input(const std::string& path);
/// The same for a mesh already in memory (generated shapes).
Input prepare_input(io::LoadedMesh loaded);

/// Prints one JSON object on stdout (and nothing else there).
inline void print_json(const nlohmann::json& j) { std::cout << j.dump(2) << "\n"; }

/// A progress line on stderr that rewrites itself when stderr is a terminal.
void progress_line(const std::string& stage, double fraction);

}  // namespace uvbrush::cli
