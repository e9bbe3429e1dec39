include(GoogleTest)
file(GLOB UVBRUSH_TEST_SOURCES CONFIGURE_DEPENDS unit/*.cpp support/*.cpp)
add_executable(uvbrush_tests ${UVBRUSH_TEST_SOURCES})
target_include_directories(uvbrush_tests PRIVATE support ${CMAKE_SOURCE_DIR}/core/src)  # core internals for white-box tests
find_package(OpenEXR 3 REQUIRED CONFIG)  # the batch tests read the EXR back with OpenEXR,
find_package(TinyGLTF REQUIRED CONFIG)   # and the GLB with tinygltf
target_link_libraries(uvbrush_tests PRIVATE uvbrush_io uvbrush_server GTest::gtest GTest::gmock OpenEXR::OpenEXR TinyGLTF::TinyGLTF)
target_compile_definitions(uvbrush_tests PRIVATE
  UVBRUSH_MESH_DIR="${UVBRUSH_MESH_DIR}"
  UVBRUSH_CLI="$<TARGET_FILE:uvbrush>")
add_dependencies(uvbrush_tests uvbrush)
uvbrush_warnings(uvbrush_tests)
gtest_discover_tests(uvbrush_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# End-to-end test of the web front end in headless Chromium (web/tests/e2e.mjs): needs the built
# front end, node, playwright-core (web/node_modules) and /usr/bin/chromium. Exit 77 = skipped
# (loudly), which CI=true turns into a failure inside the script.
find_program(NODE node)
if(NODE AND TARGET uvbrush_web)
  add_test(NAME web_e2e
    COMMAND ${NODE} ${CMAKE_SOURCE_DIR}/web/tests/e2e.mjs --uvbrush $<TARGET_FILE:uvbrush>
            --meshes ${UVBRUSH_MESH_DIR} --out ${CMAKE_BINARY_DIR}/web-e2e)
  set_tests_properties(web_e2e PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)
endif()

# `cmake --install` into a fresh prefix, then an external CMake project, a pkg-config build and the
# installed Python module on it (tests/install/external_project.sh).
if(NOT CMAKE_BUILD_TYPE STREQUAL "Asan")  # the external build does not link the sanitizer runtimes
add_test(NAME install_external_project
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/external_project.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(install_external_project PROPERTIES TIMEOUT 600)
endif()
