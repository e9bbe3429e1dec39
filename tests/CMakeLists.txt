include(GoogleTest)
file(GLOB UVBRUSH_TEST_SOURCES CONFIGURE_DEPENDS unit/*.cpp support/*.cpp)
add_executable(uvbrush_tests ${UVBRUSH_TEST_SOURCES})
target_include_directories(uvbrush_tests PRIVATE support)
target_link_libraries(uvbrush_tests PRIVATE uvbrush_io GTest::gtest GTest::gmock)
target_compile_definitions(uvbrush_tests PRIVATE
  UVBRUSH_MESH_DIR="${UVBRUSH_MESH_DIR}"
  UVBRUSH_CLI="$<TARGET_FILE:uvbrush>")
add_dependencies(uvbrush_tests uvbrush)
uvbrush_warnings(uvbrush_tests)
gtest_discover_tests(uvbrush_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
