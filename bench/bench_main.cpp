// uvbrush-bench: prints tables of timings and quality. Usage:
//   uvbrush-bench param [--repeats N] [mesh files...]   (default: camelhead, face, lilium)
//   uvbrush-bench assist [--repeats N] [mesh files...]  (default: fandisk)
//   uvbrush-bench io [--faces N]                        (readers' peak memory per face)
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "bench.h"
#include "uvbrush/errors.h"
#include "uvbrush/process_tuning.h"

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "io-read") == 0) {  // before any process tuning
    try {
      return uvbrush::bench::io_read(argv[2]);
    } catch (const std::exception& e) {
      std::cerr << "uvbrush-bench: " << e.what() << "\n";
      return 1;
    }
  }
  uvbrush::reexec_with_transparent_huge_pages(argv);
  uvbrush::tune_allocator_for_factorizations();
  if (argc >= 2 && (std::strcmp(argv[1], "scale") == 0 || std::strcmp(argv[1], "io") == 0)) {
    try {
      const std::vector<std::string> rest(argv + 2, argv + argc);
      return std::strcmp(argv[1], "io") == 0 ? uvbrush::bench::io_bench(rest) : uvbrush::bench::scale_bench(rest);
    } catch (const std::exception& e) {
      std::cerr << "uvbrush-bench: " << e.what() << "\n";
      return 1;
    }
  }
  const bool param = argc >= 2 && std::strcmp(argv[1], "param") == 0;
  const bool assist = argc >= 2 && std::strcmp(argv[1], "assist") == 0;
  if (!param && !assist) {
    std::cerr << "usage: uvbrush-bench param|assist [--repeats N] [MESH...] | scale [--sizes 10k,100k,1M] | io [--faces N]\n";
    return 2;
  }
  int repeats = 3;
  std::vector<std::string> meshes;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeats") == 0 && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
    else meshes.emplace_back(argv[i]);
  }
  if (meshes.empty() && param)  // every shared mesh (the non-manifold ones are reported as skipped)
    for (const auto& e : std::filesystem::directory_iterator(UVBRUSH_MESH_DIR)) {
      const std::string ext = e.path().extension().string();
      if (ext == ".obj" || ext == ".off" || ext == ".ply" || ext == ".stl") meshes.push_back(e.path().string());
    }
  std::sort(meshes.begin(), meshes.end());
  if (meshes.empty() && assist) meshes.push_back(std::string(UVBRUSH_MESH_DIR) + "/fandisk.obj");
  try {
    return param ? uvbrush::bench::param_bench(meshes, repeats) : uvbrush::bench::assist_bench(meshes, repeats);
  } catch (const std::exception& e) {
    std::cerr << "uvbrush-bench: " << e.what() << "\n";
    return 1;
  }
}
