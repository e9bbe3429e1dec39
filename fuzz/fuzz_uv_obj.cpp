// Fuzzes the OBJ-with-UV path of `assist --init` and `remesh`: parse, metrics, chart check,
// a small geometry-image remesh, the grid support and a re-quantization.
#include "fuzz_common.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/remesh/geometry_image.h"
#include "uvbrush/remesh/requantize.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  UVBRUSH_FUZZ_EXPECTED_ERRORS({
    const uvbrush::io::LoadedMesh m = uvbrush::io::parse_obj(fuzz_bytes(data, size));
    if (!m.uv || m.mesh.n_faces() > 5000) return 0;
    uvbrush::uv_metrics(m.mesh, *m.uv);
    uvbrush::remesh_geometry_image(m.mesh, *m.uv, 5);
    uvbrush::grid_support(m.mesh, *m.uv);
    const uvbrush::RequantizeResult q = uvbrush::requantize_square_map(m.mesh, *m.uv, 7);
    uvbrush::remesh_geometry_image(m.mesh, q.uv, 7);
  })
  return 0;
}
