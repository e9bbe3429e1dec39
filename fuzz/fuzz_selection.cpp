// Fuzzes the selection JSON parser and the region labelling of its ids.
#include "fuzz_common.h"
#include "uvbrush/io/selection.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  UVBRUSH_FUZZ_EXPECTED_ERRORS({
    const uvbrush::RegionSets s = uvbrush::io::parse_selection_json(fuzz_bytes(data, size));
    uvbrush::region_labels(s, 1000);
  })
  return 0;
}
