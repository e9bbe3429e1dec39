// Fuzzes uvbrush's own PLY reader (ascii, binary little/big endian), then validation.
#include "fuzz_common.h"
#include "uvbrush/io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  UVBRUSH_FUZZ_EXPECTED_ERRORS({
    const uvbrush::io::LoadedMesh m = uvbrush::io::parse_ply(fuzz_bytes(data, size), "fuzz.ply");
    if (m.mesh.n_faces() < 20000) uvbrush::validate(m.mesh);
  })
  return 0;
}
