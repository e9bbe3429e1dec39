# uvbrush-bench: a table-printing benchmark (not a test). CGAL is linked here only, for the
# side-by-side comparison of parameterizers on the same square border.
find_package(CGAL QUIET)
add_executable(uvbrush-bench bench_main.cpp param_bench.cpp assist_bench.cpp scale_bench.cpp io_bench.cpp)
target_link_libraries(uvbrush-bench PRIVATE uvbrush_io)
target_compile_definitions(uvbrush-bench PRIVATE UVBRUSH_MESH_DIR="${UVBRUSH_MESH_DIR}")
if(CGAL_FOUND)
  target_link_libraries(uvbrush-bench PRIVATE CGAL::CGAL)
  target_compile_definitions(uvbrush-bench PRIVATE UVBRUSH_WITH_CGAL=1 CGAL_EIGEN3_ENABLED=1)
endif()

# uvbrush-loadtest: bounded load on a running `uvbrush serve` (tools/loadtest.sh starts one).
add_executable(uvbrush-loadtest loadtest.cpp)
target_link_libraries(uvbrush-loadtest PRIVATE uvbrush_io uvbrush_server)
if(TARGET CLI11::CLI11)
  target_link_libraries(uvbrush-loadtest PRIVATE CLI11::CLI11)
endif()
