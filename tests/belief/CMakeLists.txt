# Belief tests: tracker (NEES over 500 throws, bad input), prediction, intercept choice, GMM, KL.
# The throw simulator is the host tools' independent adaptive integrator (retro_tools/ball_flight_sim.hpp).
retro_add_test(test_belief
  SOURCES test_tracker.cpp test_kl_gmm.cpp
  LABELS belief)
target_include_directories(test_belief PRIVATE "${PROJECT_SOURCE_DIR}/host_tools/include")
target_compile_definitions(test_belief PRIVATE
  RETRO_GMM_DEFAULT_FILE="${PROJECT_SOURCE_DIR}/host_tools/data/gmm_intercept.txt")
