// Fuzzes the .dmat per-vertex label reader (through a temporary file, as the CLI reads it).
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "fuzz_common.h"
#include "uvbrush/io/selection.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/uvbrush-fuzz-labels-" + std::to_string(::getpid()) + ".dmat";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  UVBRUSH_FUZZ_EXPECTED_ERRORS({ uvbrush::io::read_vertex_labels(path, 8); })
  return 0;
}
