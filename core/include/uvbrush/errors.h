#pragma once

#include <stdexcept>
#include <string>

namespace uvbrush {

/// The input breaks the function's contract (topology, degenerate faces, sizes, option
/// ranges). Retrying won't help; the caller must change the input.
/// What the caller can change to get past an InvalidInput. Core messages describe the problem
/// only; each front end turns the hint into the name of its own control (a CLI flag, a button).
enum class Hint {
  None,
  CircleDomain,    ///< the circle domain maps this mesh (the square's constraints cannot be met)
  AllowInsertion,  ///< allowing vertex insertion (R4 chord splits) would help
  LargerGrid,      ///< a larger geometry-image size for the map's boundary would fit the cut
  LargerRemeshGrid,  ///< a larger remesh size would fit the map's cut
  AutoLuBackend    ///< the automatic LU backend choice handles this system
};

struct InvalidInput : std::invalid_argument {
  explicit InvalidInput(const std::string& what, Hint h = Hint::None) : std::invalid_argument(what), hint(h) {}
  Hint hint = Hint::None;
};

/// An option value outside its documented range (a usage error: CLI exit 2, HTTP 400).
struct InvalidOption : InvalidInput {
  using InvalidInput::InvalidInput;
};

/// A numerical step failed on input that passed validation (e.g. a factorisation).
struct SolverFailure : std::runtime_error {
  explicit SolverFailure(const std::string& what, Hint h = Hint::None) : std::runtime_error(what), hint(h) {}
  Hint hint = Hint::None;
};

/// A file could not be read, parsed or written.
struct IoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Throws InvalidInput("<where>: <what>") when `ok` is false. Always compiled in.
void require(bool ok, const char* where, const std::string& what);

}  // namespace uvbrush
