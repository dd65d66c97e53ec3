#!/usr/bin/env bash
# Instructions that lavapipe's shader code executes for one frame of a scene, counted under
# valgrind's callgrind (docs/culling.md, "Instructions counted"). On lavapipe the shaders are
# x86 code that llvmpipe compiles at run time; callgrind counts it as functions of no file
# ("???"). The count is the same from run to run to about 1e-5, where the timings of this
# project's shared hosts swing by 2x, so it shows a change of a few per cent in one run.
#
#   bash tools/count_instructions.sh BRUME_BINARY SCENE [brume bench options...]
#   AFTER_WARMUP=W bash tools/count_instructions.sh ...: the 2 frames after W warm-up frames
#
# It prints the instructions of all shader code (raster, scatter and walk passes, the frame that
# builds the tables and one more; the floor pass is left out: bench --no-floor), then each entry
# point that lavapipe calls with all it calls in turn, largest first: on a scene with lights the
# largest is the scatter pass (a compute shader, called once per workgroup), which is the figure
# to compare between scenes; the raster pass's fragment shader is called once per tile of
# fragments. (Its top functions alone can mislead: llvmpipe compiles some texel fetches into a
# function of their own, which the scatter pass calls.) It needs valgrind (apt-get install
# valgrind) and takes about a minute at 320x180 on a point-light scene, and ten on a headlamp
# pair, most of it compiling the shaders and building the tables under valgrind.
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: bash tools/count_instructions.sh BRUME_BINARY SCENE [brume bench options...]" >&2
    exit 2
fi
command -v valgrind > /dev/null || { echo "error: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
binary=$1
scene=$2
shift 2
[ -x "$binary" ] || { echo "error: $binary is not an executable (build it: cargo build --release --bin brume)" >&2; exit 1; }
[ -f "$scene" ] || { echo "error: scene $scene not found" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [ -z "${AFTER_WARMUP:-}" ]; then
    if ! valgrind --tool=callgrind --callgrind-out-file="$work/out" "$binary" bench "$scene" --frames 1 --warmup 0 --no-floor "$@" \
        > "$work/log" 2>&1; then
        tail -20 "$work/log" >&2
        echo "error: brume bench failed under valgrind (its log is above)" >&2
        exit 1
    fi
else
    # AFTER_WARMUP=W: count only the 2 frames after W warm-up frames (with --pixel-records, the
    # records are built on the host in the second frame, which callgrind's instrumentation
    # would slow 50-fold): counting is turned on when the bench says its warm-up is done.
    command -v callgrind_control > /dev/null || { echo "error: callgrind_control is not installed (valgrind)" >&2; exit 1; }
    valgrind --tool=callgrind --instr-atstart=no --callgrind-out-file="$work/out" "$binary" bench "$scene" --frames 2 \
        --warmup "$AFTER_WARMUP" --no-floor --pause-after-warmup 30 "$@" > "$work/log" 2>&1 &
    pid=$!
    until grep -q "bench: warm-up done" "$work/log"; do
        kill -0 "$pid" 2> /dev/null || { tail -20 "$work/log" >&2; echo "error: brume bench ended before its warm-up was done" >&2; exit 1; }
        sleep 1
    done
    callgrind_control -i on "$pid" > /dev/null
    if ! wait "$pid"; then
        tail -20 "$work/log" >&2
        echo "error: brume bench failed under valgrind (its log is above)" >&2
        exit 1
    fi
fi
callgrind_annotate --threshold=100 "$work/out" | awk '
    / \[\?\?\?\]$/ { n = $1; gsub(",", "", n); total += n }
    END { printf "shader instructions: %.0f\n", total }'
# In the callers tree, an entry point is a function of no file whose callers are in a library
# (lavapipe's): its cost there is all it runs, the functions it calls included.
echo "entry points (each with all it calls), largest first:"
callgrind_annotate --tree=caller --inclusive=yes --threshold=100 "$work/out" | awk '
    function flush() { if (jit && entry > 0) printf "  %.0f instructions, %d calls: %s\n", entry, calls, name; entry = 0; calls = 0; jit = 0 }
    /^$/ { flush(); next }
    / < / && /\[\// { n = $1; gsub(",", "", n); entry += n; c = $0; sub(/.*\(/, "", c); sub(/x\).*/, "", c); gsub(",", "", c); calls += c; next }
    / \* / { jit = ($0 ~ /\[\?\?\?\]$/); for (i = 1; i <= NF; i++) if ($i ~ /^\?\?\?:/) name = $i }
    END { flush() }' | sort -k1 -n -r | head -4
