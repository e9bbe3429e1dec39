cmake_minimum_required(VERSION 3.25)
project(uvbrush VERSION 0.1.0 LANGUAGES CXX)

option(UVBRUSH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(UVBRUSH_BUILD_BENCH "Build the benchmark (links CGAL for comparisons)" ON)
option(UVBRUSH_STRICT "Treat warnings as errors" OFF)
option(UVBRUSH_PYTHON "Build the Python module (pybind11, numpy) when they are found" ON)
option(UVBRUSH_FUZZ "Build the libFuzzer targets (clang); turns tests, bench and CLI off" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries are also linked into the Python module (a shared object).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# ASan + UBSan build type: cmake -DCMAKE_BUILD_TYPE=Asan
set(CMAKE_CXX_FLAGS_ASAN "-O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined")
set(CMAKE_EXE_LINKER_FLAGS_ASAN "-fsanitize=address,undefined")
set(CMAKE_SHARED_LINKER_FLAGS_ASAN "-fsanitize=address,undefined")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(warnings)

set(UVBRUSH_MESH_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/meshes" CACHE PATH "Folder of the shared test meshes")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(SuiteSparseLibs REQUIRED)   # cmake/FindSuiteSparseLibs.cmake: UMFPACK, KLU, CHOLMOD
find_package(assimp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 QUIET)

if(UVBRUSH_FUZZ)
  set(UVBRUSH_BUILD_TESTS OFF)
  set(UVBRUSH_BUILD_BENCH OFF)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
if(UVBRUSH_BUILD_TESTS)
  enable_testing()  # before python/ and install/ register their tests
endif()
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(server)
add_subdirectory(web)
if(UVBRUSH_FUZZ)
  add_subdirectory(fuzz)
else()
  add_subdirectory(cli)
  if(UVBRUSH_PYTHON)
    add_subdirectory(python)
    add_subdirectory(blender)
  endif()
endif()
include(packaging)  # cmake --install: headers, libraries, uvbrushConfig.cmake, uvbrush.pc

if(UVBRUSH_BUILD_TESTS)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(UVBRUSH_BUILD_BENCH)
  find_package(benchmark QUIET)
  add_subdirectory(bench)
endif()
