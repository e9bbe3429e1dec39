file(GLOB_RECURSE UVBRUSH_CORE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(uvbrush_core ${UVBRUSH_CORE_SOURCES})
add_library(uvbrush::core ALIAS uvbrush_core)
set_target_properties(uvbrush_core PROPERTIES EXPORT_NAME core)
target_include_directories(uvbrush_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE src)
target_link_libraries(uvbrush_core PUBLIC Eigen3::Eigen PRIVATE SuiteSparse::libs TBB::tbb)
target_compile_features(uvbrush_core PUBLIC cxx_std_20)
set_source_files_properties(src/version.cpp PROPERTIES COMPILE_DEFINITIONS UVBRUSH_VERSION="${PROJECT_VERSION}")
uvbrush_warnings(uvbrush_core)
