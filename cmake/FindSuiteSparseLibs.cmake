# Debian ships SuiteSparse without CMake config files: find the libraries we use by hand. LAPACK and
# BLAS are SuiteSparse's own, and the multifrontal solver calls them for its larger fronts.
find_path(SUITESPARSE_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse)
foreach(lib umfpack klu btf cholmod amd colamd camd ccolamd suitesparseconfig lapack blas)
  find_library(SUITESPARSE_${lib}_LIBRARY NAMES ${lib})
  list(APPEND SUITESPARSE_LIBRARIES ${SUITESPARSE_${lib}_LIBRARY})
  list(APPEND _ss_required SUITESPARSE_${lib}_LIBRARY)
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(SuiteSparseLibs DEFAULT_MSG SUITESPARSE_INCLUDE_DIR ${_ss_required})
if(SuiteSparseLibs_FOUND AND NOT TARGET SuiteSparse::libs)
  add_library(SuiteSparse::libs INTERFACE IMPORTED)
  set_target_properties(SuiteSparse::libs PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${SUITESPARSE_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${SUITESPARSE_LIBRARIES}")
endif()
