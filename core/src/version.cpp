#include "uvbrush/version.h"

namespace uvbrush {

const char* version() { return UVBRUSH_VERSION; }

}  // namespace uvbrush
