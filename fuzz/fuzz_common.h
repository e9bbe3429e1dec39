#pragma once
// Shared body of the fuzz targets: every documented failure is an exception of our hierarchy;
// anything else (a crash, a sanitizer report, another exception type) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/validate.h"

#define UVBRUSH_FUZZ_EXPECTED_ERRORS(body)          \
  try {                                             \
    body                                            \
  } catch (const uvbrush::IoError&) {               \
  } catch (const uvbrush::InvalidInput&) {          \
  } catch (const uvbrush::SolverFailure&) {         \
  }

inline std::string fuzz_bytes(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }
