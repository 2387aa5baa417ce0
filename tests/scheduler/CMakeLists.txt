# A sharded `retro sweep` on real schedulers: a Slurm job array plus a dependent merge job on a one-node
# Slurm cluster that the test starts on localhost (Debian slurm-wlm + munge, as root), and GNU parallel
# with a hosts file (Debian parallel). Label scheduler; each compares the merged table with a one-machine
# run. Small: a few throws each.
if(NOT TARGET retro OR NOT TARGET sim_hal)
  return()
endif()
find_program(RETRO_SLURMCTLD slurmctld PATHS /usr/sbin)
find_program(RETRO_SLURMD slurmd PATHS /usr/sbin)
find_program(RETRO_MUNGED munged PATHS /usr/sbin)
find_program(RETRO_SBATCH sbatch)
if(RETRO_SLURMCTLD AND RETRO_SLURMD AND RETRO_MUNGED AND RETRO_SBATCH)
  add_test(NAME scheduler.slurm_job_array_sweep
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep_test.sh $<TARGET_FILE:retro> ${PROJECT_SOURCE_DIR})
  # PATH: slurmctld and slurmd are in /usr/sbin
  set_tests_properties(scheduler.slurm_job_array_sweep PROPERTIES LABELS "scheduler" TIMEOUT 900
                       ENVIRONMENT "PATH=/usr/sbin:/usr/bin:/sbin:/bin")
else()
  retro_missing_test_package("slurm-wlm munge" "scheduler.slurm_job_array_sweep (a sweep as a Slurm job array)")
endif()
find_program(RETRO_GNU_PARALLEL parallel)
if(RETRO_GNU_PARALLEL)
  add_test(NAME scheduler.gnu_parallel_sweep
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/parallel_sweep_test.sh $<TARGET_FILE:retro> ${PROJECT_SOURCE_DIR})
  set_tests_properties(scheduler.gnu_parallel_sweep PROPERTIES LABELS "scheduler" TIMEOUT 600)
else()
  retro_missing_test_package(parallel "scheduler.gnu_parallel_sweep (a sweep across hosts with GNU parallel)")
endif()
