# The HTTP API of `uvbrush serve` on Debian's cpp-httplib (libcpp-httplib-dev: the split build,
# so the header's feature macros must match the shared library's: taken from its pkg-config file).
file(GLOB UVBRUSH_SERVER_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(uvbrush_server ${UVBRUSH_SERVER_SOURCES})
target_include_directories(uvbrush_server PUBLIC include)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(uvbrush_server PUBLIC uvbrush_io PkgConfig::HTTPLIB Threads::Threads)
uvbrush_warnings(uvbrush_server)
