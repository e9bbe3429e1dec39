# The browser front end (TypeScript, three.js, three-mesh-bvh), built by Vite from the npm
# registry into ${CMAKE_BINARY_DIR}/web/dist, which `uvbrush serve` serves.
option(UVBRUSH_BUILD_WEB "Build the web front end with npm + Vite" ON)
set(UVBRUSH_WEB_DIST "${CMAKE_BINARY_DIR}/web/dist" CACHE INTERNAL "built front end")
if(NOT UVBRUSH_BUILD_WEB OR UVBRUSH_FUZZ)
  return()
endif()
find_program(NPM npm)
if(NOT NPM)
  message(WARNING "npm not found: the web front end is not built (uvbrush serve shows a notice; tools/setup.sh installs npm)")
  return()
endif()
set(web_dir ${CMAKE_CURRENT_SOURCE_DIR})
file(GLOB_RECURSE web_sources CONFIGURE_DEPENDS ${web_dir}/src/* ${web_dir}/index.html)
set(stamp_install ${CMAKE_BINARY_DIR}/web/npm-install.stamp)
add_custom_command(
  OUTPUT ${stamp_install}
  COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${stamp_install}
  DEPENDS ${web_dir}/package.json ${web_dir}/package-lock.json
  WORKING_DIRECTORY ${web_dir}
  COMMENT "npm ci (web front end)")
add_custom_command(
  OUTPUT ${UVBRUSH_WEB_DIST}/index.html
  COMMAND ${NPM} run --silent build -- --outDir ${UVBRUSH_WEB_DIST} --emptyOutDir
  DEPENDS ${stamp_install} ${web_sources} ${web_dir}/vite.config.ts ${web_dir}/tsconfig.json
  WORKING_DIRECTORY ${web_dir}
  COMMENT "vite build (web front end)")
add_custom_target(uvbrush_web ALL DEPENDS ${UVBRUSH_WEB_DIST}/index.html)
