#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace uvbrush::bench {

inline double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// `uvbrush-bench param [MESHES...]`: our parameterizers and CGAL's on the same square border.
int param_bench(const std::vector<std::string>& meshes, int repeats);
/// `uvbrush-bench assist [MESHES...]`: spring re-solve and 10 descent sweeps (default: fandisk).
int assist_bench(const std::vector<std::string>& meshes, int repeats);

/// `uvbrush-bench scale [--sizes 10k,100k,1M] [--family torus|armadillo]`: the pipeline stage by stage.
int scale_bench(const std::vector<std::string>& args);

/// `uvbrush-bench io [--faces N]`: each mesh reader's peak memory per input face (default 1M faces).
int io_bench(const std::vector<std::string>& args);
/// The child of io_bench: reads one file, prints "peak-KB seconds faces".
int io_read(const std::string& file);

}  // namespace uvbrush::bench
