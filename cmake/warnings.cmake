# Project-wide warning flags; -Werror only under UVBRUSH_STRICT (CI).
function(uvbrush_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)  # -Wrestrict: GCC 12 false positives in <string>; clang has no such option
  if(UVBRUSH_STRICT)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
