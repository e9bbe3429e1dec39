#pragma once

namespace uvbrush {

/// The library's version ("0.1.0"), as every JSON report's "uvbrush_version" gives it.
const char* version();

}  // namespace uvbrush
