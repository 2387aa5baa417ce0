method: oracle
duration_s: 1.0
intercept:
  r_min_m: 0.2
  r_max_m: 0.7
