#!/usr/bin/env bash
# Instructions that lavapipe's shader code executes for one frame of a scene, counted under
# valgrind's callgrind (docs/culling.md, "Instructions counted"). On lavapipe the shaders are
# x86 code that llvmpipe compiles at run time; callgrind counts it as functions of no file
# ("???"). The count is the same from run to run to about 1e-5, where the timings of this
# project's shared hosts swing by 2x, so it shows a change of a few per cent in one run.
#
#   bash tools/count_instructions.sh BRUME_BINARY SCENE [brume bench options...]
#
# It prints the instructions of all shader code (raster, scatter and floor passes, one frame,
# no warm-up) and of the three largest shader functions. It needs valgrind (apt-get install
# valgrind) and takes about a minute at 320x180, most of it compiling the shaders under valgrind.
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
if ! valgrind --tool=callgrind --callgrind-out-file="$work/out" "$binary" bench "$scene" --frames 1 --warmup 0 "$@" \
    > "$work/log" 2>&1; then
    tail -20 "$work/log" >&2
    echo "error: brume bench failed under valgrind (its log is above)" >&2
    exit 1
fi
callgrind_annotate --threshold=100 "$work/out" | awk '
    / \[\?\?\?\]$/ { n = $1; gsub(",", "", n); total += n; if (shown < 3) { top[++shown] = n } }
    END {
        printf "shader instructions: %.0f\n", total
        for (i = 1; i <= shown; i++) printf "  function %d: %.0f\n", i, top[i]
    }'
