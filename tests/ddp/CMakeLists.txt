# DDP solver tests (owner: DDP engineer). One executable for the generic solver and the Panda problems,
# one for the comparison with Ipopt (test-only dependency, coinor-libipopt-dev).
retro_add_test(test_ddp SOURCES test_ddp_lq.cpp test_ddp_panda.cpp LABELS ddp)
retro_add_test(test_ddp_robustness SOURCES test_ddp_robustness.cpp LABELS ddp long)

find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
retro_add_test(test_ddp_ipopt SOURCES test_ddp_ipopt.cpp LIBS PkgConfig::IPOPT LABELS ddp)

# End-to-end test of `retro plan` (needs the host tool).
if(TARGET retro)
  find_package(nlohmann_json 3.10 REQUIRED)
  retro_add_test(test_ddp_plan SOURCES test_ddp_plan.cpp LIBS nlohmann_json::nlohmann_json LABELS ddp tools)
  target_compile_definitions(test_ddp_plan PRIVATE RETRO_TOOL_PATH="$<TARGET_FILE:retro>")
  add_dependencies(test_ddp_plan retro)
endif()
