#!/usr/bin/env bash
# Issue 13's cost-against-lights figures: `brume bench --against-no-cull` on the sweep scenes of
# tools/make_city.py (10, 30, 100 and 300 point street lights, 1280×720), one run, then the plot
# (tools/plot_lights.py). Writes docs/cost-vs-lights.csv and docs/cost-vs-lights.svg.
# Usage (from the repo root, after `cargo build --release`): bash tools/bench_lights.sh [FRAMES]
set -euo pipefail
frames="${1:-2}"
brume=target/release/brume
csv=docs/cost-vs-lights.csv
device=$($brume devices 2>/dev/null | head -1 | sed 's/^[^:]*: *//')
echo "lights,culled_ms,unculled_ms,floor_ms,evaluated_mean,evaluated_max,max_rel_diff,p99_rel_diff" > "$csv.tmp"
for n in 10 30 100 300; do
    out=$($brume bench "assets/scenes/city/lights-$n.toml" --frames "$frames" --warmup 1 --against-no-cull)
    echo "$out"
    culled=$(sed -n 's/^  scatter *\([0-9.]*\) ms.*/\1/p' <<<"$out")
    unculled=$(sed -n 's/^  no cull *\([0-9.]*\) ms.*/\1/p' <<<"$out")
    # The floor on the host's clock: lavapipe's timestamps around it are unreliable (docs/culling.md).
    floor=$(sed -n 's/^  floor .*; \([0-9.]*\) ms on the host.*/\1/p' <<<"$out")
    mean=$(sed -n 's/.*evaluated per pixel mean \([0-9.]*\), max \([0-9]*\) of.*/\1/p' <<<"$out")
    max=$(sed -n 's/.*evaluated per pixel mean \([0-9.]*\), max \([0-9]*\) of.*/\2/p' <<<"$out")
    diff=$(sed -n 's/.*max relative difference \([0-9.e+-]*\), p99 \([0-9.e+-]*\) .*/\1/p' <<<"$out")
    p99=$(sed -n 's/.*max relative difference \([0-9.e+-]*\), p99 \([0-9.e+-]*\) .*/\2/p' <<<"$out")
    echo "$n,$culled,$unculled,$floor,$mean,$max,$diff,$p99" >> "$csv.tmp"
done
mv "$csv.tmp" "$csv"
python3 tools/plot_lights.py "$csv" docs/cost-vs-lights.svg "$device"
