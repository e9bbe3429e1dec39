// uvbrush-bench: prints tables of timings and quality. Usage:
//   uvbrush-bench param [--repeats N] [mesh files...]   (default: camelhead, face, lilium)
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "bench.h"
#include "uvbrush/errors.h"
#include "uvbrush/solver/sparse_lu.h"

int main(int argc, char** argv) {
  uvbrush::tune_allocator_for_factorizations();
  if (argc < 2 || std::strcmp(argv[1], "param") != 0) {
    std::cerr << "usage: uvbrush-bench param [--repeats N] [MESH...]\n";
    return 2;
  }
  int repeats = 3;
  std::vector<std::string> meshes;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeats") == 0 && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
    else meshes.emplace_back(argv[i]);
  }
  if (meshes.empty())
    for (const char* m : {"camelhead.off", "face.obj", "lilium.obj"}) meshes.push_back(std::string(UVBRUSH_MESH_DIR) + "/" + m);
  try {
    return uvbrush::bench::param_bench(meshes, repeats);
  } catch (const std::exception& e) {
    std::cerr << "uvbrush-bench: " << e.what() << "\n";
    return 1;
  }
}
