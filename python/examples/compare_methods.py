"""Load a scenario, run two methods on it, compare them and plot the hand-ball distance.

    PYTHONPATH=build/release/python /usr/bin/python3 python/examples/compare_methods.py SCENARIO.yaml out.png

(docs/howto-python.md walks through it.)
"""
import sys

import numpy as np
import matplotlib

matplotlib.use("Agg")  # write a file; no display needed
import matplotlib.pyplot as plt

import retro

scenario, output = sys.argv[1], sys.argv[2]
runs = {}
for method in ("retro_sensitivity", "warm_start_mpc"):
    summary, trace = retro.run_catch(scenario=scenario, method=method)
    runs[method] = (summary, trace)
    print(f"{method:18s} {'CAUGHT' if summary['caught'] else 'missed':7s} "
          f"miss {1e3 * summary['miss_distance_m']:6.1f} mm  cost {summary['cost']:9.4g}  "
          f"adjustments {summary['adjustments']:3d}  replans {summary['replans']:3d}")

fig, ax = plt.subplots(figsize=(7, 3.5))
for method, (summary, trace) in runs.items():
    ball = np.stack([trace["ball_x"], trace["ball_y"], trace["ball_z"]], axis=1)
    hand = np.stack([trace["tcp_x"], trace["tcp_y"], trace["tcp_z"]], axis=1)
    distance = np.linalg.norm(ball - hand, axis=1)
    flying = trace["ball_phase"] == 2
    ax.plot(trace["t_s"][flying], 1e3 * distance[flying], label=f"{method} ({summary['miss_distance_m'] * 1e3:.1f} mm)")
ax.set_xlabel("t (s)")
ax.set_ylabel("hand-ball distance (mm)")
ax.set_yscale("log")
ax.legend()
fig.tight_layout()
fig.savefig(output, dpi=100)
print(f"wrote {output}")
