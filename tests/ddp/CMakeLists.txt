# DDP solver tests (owner: DDP engineer). One executable for the generic solver and the Panda problems,
# one for the comparison with Ipopt (test-only dependency, coinor-libipopt-dev).
retro_add_test(test_ddp SOURCES test_ddp_lq.cpp test_ddp_panda.cpp LABELS ddp)
retro_add_test(test_ddp_robustness SOURCES test_ddp_robustness.cpp LABELS ddp long)

find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
endif()
if(TARGET PkgConfig::IPOPT)
  retro_add_test(test_ddp_ipopt SOURCES test_ddp_ipopt.cpp LIBS PkgConfig::IPOPT LABELS ddp)
else()
  retro_missing_test_package(coinor-libipopt-dev "test_ddp_ipopt (the DDP against Ipopt)")
endif()

# End-to-end test of `retro plan` (needs the host tool).
if(TARGET retro)
  find_package(nlohmann_json 3.10 REQUIRED)
  retro_add_test(test_ddp_plan SOURCES test_ddp_plan.cpp LIBS nlohmann_json::nlohmann_json LABELS ddp tools)
  target_compile_definitions(test_ddp_plan PRIVATE RETRO_TOOL_PATH="$<TARGET_FILE:retro>")
  add_dependencies(test_ddp_plan retro)
endif()
