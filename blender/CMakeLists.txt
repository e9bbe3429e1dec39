# The Blender add-on (blender/uvbrush_blender): copied into build/blender with a _paths.py naming
# the built module's folder, installed into PREFIX/share/uvbrush/blender naming the installed one.
# Tested in Debian's Blender, headless, when it is installed.
set(UVBRUSH_ADDON_BUILD ${CMAKE_BINARY_DIR}/blender/uvbrush_blender)
configure_file(uvbrush_blender/__init__.py ${UVBRUSH_ADDON_BUILD}/__init__.py COPYONLY)
file(WRITE ${UVBRUSH_ADDON_BUILD}/_paths.py "MODULE_DIRS = [\"${CMAKE_BINARY_DIR}/python\"]\n")
if(DEFINED UVBRUSH_PYTHON_INSTALL_DIR)
  install(FILES uvbrush_blender/__init__.py DESTINATION ${CMAKE_INSTALL_DATADIR}/uvbrush/blender/uvbrush_blender)
  install(CODE "file(WRITE \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/uvbrush/blender/uvbrush_blender/_paths.py\"
    \"MODULE_DIRS = [\\\"\${CMAKE_INSTALL_PREFIX}/${UVBRUSH_PYTHON_INSTALL_DIR}\\\"]\\n\")")
endif()

if(UVBRUSH_BUILD_TESTS)
  find_program(BLENDER blender)
  if(BLENDER AND TARGET uvbrush_python)
    add_test(NAME blender_addon
      COMMAND ${BLENDER} -b --factory-startup --python ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_addon.py --
              --addons ${CMAKE_BINARY_DIR}/blender --meshes ${UVBRUSH_MESH_DIR} --out ${CMAKE_BINARY_DIR}/blender-test)
    set_tests_properties(blender_addon PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
    add_test(NAME blender_glb_import
      COMMAND ${BLENDER} -b --factory-startup --python ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_glb_import.py --
              --uvbrush $<TARGET_FILE:uvbrush> --out ${CMAKE_BINARY_DIR}/blender-glb)
    set_tests_properties(blender_glb_import PROPERTIES TIMEOUT 300)
  else()
    add_test(NAME blender_addon COMMAND sh -c "echo 'SKIPPED: Blender or the Python module is missing (apt-get install blender)'; [ \"$CI\" = true ] && exit 1; exit 77")
    set_tests_properties(blender_addon PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endif()
