# Real-time factor of the CVODE plant at the 1 kHz control rate, and how it changes with the tolerances,
# the Jacobian and the drive mode (docs/plant.md has the figures and the command).
retro_add_benchmark(bench_sim_plant SOURCES bench_plant.cpp LIBS retro::sim_hal)
