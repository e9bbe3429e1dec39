#include "uvbrush/errors.h"

namespace uvbrush {

void require(bool ok, const char* where, const std::string& what) {
  if (!ok) throw InvalidInput(std::string(where) + ": " + what);
}

}  // namespace uvbrush
