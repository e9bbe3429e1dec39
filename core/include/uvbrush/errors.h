#pragma once

#include <stdexcept>
#include <string>

namespace uvbrush {

/// The input breaks the function's contract (topology, degenerate faces, sizes, option
/// ranges). Retrying won't help; the caller must change the input.
struct InvalidInput : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// A numerical step failed on input that passed validation (e.g. a factorisation).
struct SolverFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A file could not be read, parsed or written.
struct IoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Throws InvalidInput("<where>: <what>") when `ok` is false. Always compiled in.
void require(bool ok, const char* where, const std::string& what);

}  // namespace uvbrush
