// Fuzzes the selection JSON parser and the region labelling of its ids. An input starting with
// 0xFF is nested: its second byte times 1000 levels of [ ] around the rest, as the value of
// "adjust" (100,000 levels once overflowed the stack; the parser refuses beyond 64).
#include "fuzz_common.h"
#include "uvbrush/io/selection.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text = fuzz_bytes(data, size);
  if (size >= 2 && data[0] == 0xFF) {
    const std::size_t depth = std::size_t(data[1]) * 1000;
    text = "{\"adjust\": " + std::string(depth, '[') + text.substr(2) + std::string(depth, ']') + "}";
  }
  UVBRUSH_FUZZ_EXPECTED_ERRORS({
    const uvbrush::RegionSets s = uvbrush::io::parse_selection_json(text);
    uvbrush::region_labels(s, 1000);
  })
  return 0;
}
