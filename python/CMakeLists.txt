# The Python module `uvbrush` (pybind11 from Debian's pybind11-dev, numpy from python3-numpy),
# built for Debian's /usr/bin/python3 unless -DPython_EXECUTABLE says otherwise (the first python3
# on PATH may be another interpreter, without numpy). Importable from build/python; installed
# into the prefix's site-packages.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
if(Python_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()

if(NOT pybind11_FOUND)
  message(WARNING "uvbrush: pybind11 or Python development files not found: the Python module is not built "
                  "(apt-get install pybind11-dev python3-pybind11 python3-dev python3-numpy python3-pytest)")
  if(UVBRUSH_BUILD_TESTS)
    add_test(NAME python_module COMMAND sh -c "echo 'SKIPPED: the Python module was not built (pybind11 missing)'; [ \"$CI\" = true ] && exit 1; exit 77")
    set_tests_properties(python_module PROPERTIES SKIP_RETURN_CODE 77)
  endif()
  return()
endif()

pybind11_add_module(uvbrush_python src/module.cpp)
set_target_properties(uvbrush_python PROPERTIES OUTPUT_NAME uvbrush LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(uvbrush_python PRIVATE uvbrush_io)
target_compile_definitions(uvbrush_python PRIVATE UVBRUSH_VERSION="${PROJECT_VERSION}")
uvbrush_warnings(uvbrush_python)

# Debian's interpreters look in PREFIX/lib/python3.X/dist-packages (for /usr/local) rather than
# site-packages: take the folder name the interpreter itself uses.
execute_process(COMMAND ${Python_EXECUTABLE} -c
  "import sys; d = 'dist-packages' if any(p.endswith('dist-packages') for p in sys.path) else 'site-packages'; print(f'lib/python{sys.version_info[0]}.{sys.version_info[1]}/{d}')"
  OUTPUT_VARIABLE _uvbrush_site OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT _uvbrush_site)
  set(_uvbrush_site lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
endif()
set(UVBRUSH_PYTHON_INSTALL_DIR ${_uvbrush_site} CACHE STRING "Where cmake --install puts the Python module (relative to the prefix)")
install(TARGETS uvbrush_python LIBRARY DESTINATION ${UVBRUSH_PYTHON_INSTALL_DIR})

if(UVBRUSH_BUILD_TESTS)
  add_test(NAME python_tests
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;UVBRUSH_MESH_DIR=${UVBRUSH_MESH_DIR};UVBRUSH_CLI=$<TARGET_FILE:uvbrush>"
    TIMEOUT 600)
endif()
