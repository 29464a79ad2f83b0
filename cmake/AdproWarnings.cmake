# adpro_set_warnings(<target>): the warning set every adpro-owned target compiles with.
# Third-party headers are included as SYSTEM so that these apply to our code only.
function(adpro_set_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Woverloaded-virtual -Wformat=2
    -Wimplicit-fallthrough)
  if(ADPRO_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
