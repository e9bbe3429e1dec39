# `cmake --install build --prefix P`: the public headers, the static libraries uvbrush_core and
# uvbrush_io, the CLI, and the files that let another project use them:
#   find_package(uvbrush CONFIG) -> uvbrush::core, uvbrush::io (P/lib/cmake/uvbrush)
#   pkg-config uvbrush             (P/lib/pkgconfig/uvbrush.pc)
# The libraries are static, so their private Debian dependencies (SuiteSparse, TBB, Assimp, libpng)
# travel with them: the config file finds them again, the .pc file lists them.
include(CMakePackageConfigHelpers)
set(UVBRUSH_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/uvbrush)

install(TARGETS uvbrush_core uvbrush_io EXPORT uvbrushTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/include/ ${PROJECT_SOURCE_DIR}/io/include/
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(TARGET uvbrush)
  install(TARGETS uvbrush RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(EXPORT uvbrushTargets NAMESPACE uvbrush:: DESTINATION ${UVBRUSH_CMAKE_DIR})

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/uvbrushConfig.cmake.in
  ${PROJECT_BINARY_DIR}/uvbrushConfig.cmake INSTALL_DESTINATION ${UVBRUSH_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/uvbrushConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/uvbrushConfig.cmake ${PROJECT_BINARY_DIR}/uvbrushConfigVersion.cmake
  ${PROJECT_SOURCE_DIR}/cmake/FindSuiteSparseLibs.cmake
  DESTINATION ${UVBRUSH_CMAKE_DIR})

file(RELATIVE_PATH UVBRUSH_PC_TO_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")  # relocatable
configure_file(${PROJECT_SOURCE_DIR}/cmake/uvbrush.pc.in ${PROJECT_BINARY_DIR}/uvbrush.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/uvbrush.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
