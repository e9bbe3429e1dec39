file(GLOB_RECURSE UVBRUSH_IO_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(uvbrush_io ${UVBRUSH_IO_SOURCES})
add_library(uvbrush::io ALIAS uvbrush_io)
set_target_properties(uvbrush_io PROPERTIES EXPORT_NAME io)
target_include_directories(uvbrush_io
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(PNG REQUIRED)
find_package(OpenEXR 3 REQUIRED CONFIG)   # geometry images as float EXR
find_package(TinyGLTF REQUIRED CONFIG)    # glTF / GLB output
target_link_libraries(uvbrush_io PUBLIC uvbrush_core nlohmann_json::nlohmann_json PRIVATE assimp::assimp PNG::PNG OpenEXR::OpenEXR TinyGLTF::TinyGLTF TBB::tbb)
uvbrush_warnings(uvbrush_io)
