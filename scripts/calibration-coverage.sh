#!/usr/bin/env bash
# The coverage study of docs/calibration.md §8: 20 small trials of `trackdet calibrate`, each
# against a history made by `trackdet run` with a known settlement scale (2.0) and its own seed.
# Prints each trial's posterior and the count of 90 % intervals covering the truth.
# Usage: scripts/calibration-coverage.sh [TRACKDET] [TRIALS]   (needs python3 with pyarrow)
set -euo pipefail
bin=${1:-target/debug/trackdet}
trials=${2:-20}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
scenario() {
  cat <<TOML
name = "calibration-test"
seed = 7
realisations = 1
horizon_years = 4
cycle = { years = 1.0 }
[route]
length_m = 200
section_m = 50
dx_m = 0.1
track = "hunt-standard"
solver = "lumped"
[route.irregularity]
vertical_psd = "hunt-vertical"
band_m = [1.0, 70.0]
[route.ballast]
variability_cov = 0.1
settlement_scale = $1
[settlement]
law = "shenton"
sleeper_factor = 1.1
[[policy]]
name = "freight"
traffic = [{ vehicle = "hunt-freight-25t", speed_kmh = 96, mgt_per_year = 20.0 }]
TOML
}
scenario 2.0 > "$dir/truth.toml"
scenario 1.0 > "$dir/prior.toml"
covered=0
for k in $(seq 1 "$trials"); do
  "$bin" run "$dir/truth.toml" --seed $((100 + k)) --out "$dir/record$k" --quiet > /dev/null
  python3 - "$dir/record$k/cycles.parquet" "$dir/history$k.csv" <<'PY'
import sys, pyarrow.parquet as pq
t = pq.read_table(sys.argv[1]).to_pydict()
with open(sys.argv[2], "w") as out:
    out.write("years,start_m,end_m,sd_d1_mm\n")
    for i in range(len(t["years"])):
        if t["realisation"][i] == 0:
            out.write(f"{t['years'][i]},{t['start_m'][i]},{t['end_m'][i]},{t['sd_d1_mm'][i]}\n")
PY
  line=$("$bin" calibrate "$dir/prior.toml" --history "$dir/history$k.csv" \
    --parameters settlement_scale --budget 200 --seed "$k" --out "$dir/fit$k.toml" --quiet |
    grep 'settlement_scale:')
  echo "trial $k:$line"
  read -r low high < <(echo "$line" | sed -E 's/.*interval ([0-9.]+) to ([0-9.]+).*/\1 \2/')
  if python3 -c "import sys; sys.exit(0 if $low <= 2.0 <= $high else 1)"; then
    covered=$((covered + 1))
  fi
done
echo "90 % intervals covering the truth 2.0: $covered of $trials"
