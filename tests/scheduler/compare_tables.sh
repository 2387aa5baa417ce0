#!/bin/bash
# compare_tables.sh a.csv b.csv: exit 0 when the two sweep tables are equal apart from the measured
# compute-time columns (tick_us_median, tick_us_max, compute_ms_total: found by name in the header).
set -euo pipefail
strip() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "tick_us_median" || $i == "tick_us_max" || $i == "compute_ms_total") drop[i] = 1 }
           { s = ""; for (i = 1; i <= NF; ++i) if (!(i in drop)) s = s $i ","; print s }' "$1"
}
if ! diff <(strip "$1") <(strip "$2"); then
  echo "compare_tables: $1 and $2 differ (compute-time columns aside)" >&2
  exit 1
fi
