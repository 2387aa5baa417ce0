# Deployment HAL figures (run by hand; docs/hal.md): real-time loop wake-up latency.
retro_add_benchmark(rt_latency SOURCES rt_latency.cpp LIBS retro::hal_linux)
retro_add_benchmark(bus_load SOURCES bus_load.cpp LIBS retro::hal)
