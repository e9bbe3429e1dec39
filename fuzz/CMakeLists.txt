# libFuzzer targets (clang only): cmake -S . -B build-fuzz -DUVBRUSH_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++
# Run them with tools/fuzz.sh.
foreach(target obj off ply assimp_stl assimp_glb selection uv_obj labels)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE uvbrush_io)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(fuzz_server fuzz_server.cpp)
target_link_libraries(fuzz_server PRIVATE uvbrush_server)
target_link_options(fuzz_server PRIVATE -fsanitize=fuzzer)
add_executable(make_fuzz_corpus make_corpus.cpp)
target_link_libraries(make_fuzz_corpus PRIVATE uvbrush_io)
target_link_options(make_fuzz_corpus PRIVATE -fsanitize=fuzzer-no-link)
