# Warning policy. Every target of ours calls retro_target_warnings(); firmware_core is stricter.
add_library(retro_warnings INTERFACE)
target_compile_options(retro_warnings INTERFACE -Wall -Wextra -Wpedantic -Werror ${RETRO_ARCH_FLAGS})
# -ffp-contract=off: FMA contraction is a compiler choice that can differ between optimisation levels;
# turning it off keeps Release and Sanitize builds bit-identical (docs/conventions.md, determinism).
target_compile_options(retro_warnings INTERFACE -ffp-contract=off)

add_library(retro_warnings_strict INTERFACE)
target_link_libraries(retro_warnings_strict INTERFACE retro_warnings)
target_compile_options(retro_warnings_strict INTERFACE -Wshadow -Wconversion)

function(retro_target_warnings target)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:retro_warnings>)
endfunction()
function(retro_target_warnings_strict target)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:retro_warnings_strict>)
endfunction()
