# undergrowth_target_defaults(<target>): warnings (+ optional -Werror and sanitizers) for
# targets we compile. Never PUBLIC/INTERFACE: consumers keep their own flags.
function(undergrowth_target_defaults target)
  target_compile_options(${target} PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-Wall -Wextra -Wpedantic -Wshadow
      -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast
      -Woverloaded-virtual>
    $<$<CXX_COMPILER_ID:MSVC>:/W4 /permissive->)
  if(UNDERGROWTH_WERROR)
    target_compile_options(${target} PRIVATE
      $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-Werror> $<$<CXX_COMPILER_ID:MSVC>:/WX>)
  endif()
  if(UNDERGROWTH_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=${UNDERGROWTH_SANITIZE}
                                             -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(${target} PRIVATE -fsanitize=${UNDERGROWTH_SANITIZE})
  endif()
endfunction()
