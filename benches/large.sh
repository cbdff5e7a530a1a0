#!/usr/bin/env bash
# Whole-process runs on large lattices (issue 11): peak resident memory and
# time, for one or more cellagg binaries side by side, at density 0.05.
#
#   benches/large.sh OUT.csv BINARY [BINARY ...]
#
# Rows: binary, L, n0, t_max, wall_s, user_s, max_rss_kb. Scenarios: the
# first 10 sweeps at L = 1000, 2000, 4000, 8000 (memory and time per sweep
# against L), L = 4000 to t = 1000 (every binary), and L = 10000 with
# n0 = 5 000 000 to t = 100 (the first binary only). Needs GNU time
# (/usr/bin/time). Each run writes into a fresh temporary folder.
set -euo pipefail
out=$1
shift
echo "binary,L,n0,t_max,wall_s,user_s,max_rss_kb" > "$out"
one() {
    local bin=$1 l=$2 n0=$3 t=$4 dir
    dir=$(mktemp -d)
    /usr/bin/time -o "$dir/time" -f "%e,%U,%M" \
        "$bin" run -q --set "L=$l" --set "n0=$n0" --t-max "$t" --out "$dir/run" >/dev/null
    echo "$(basename "$bin"),$l,$n0,$t,$(cat "$dir/time")" | tee -a "$out"
    rm -rf "$dir"
}
for l in 1000 2000 4000 8000; do
    for bin in "$@"; do
        one "$bin" "$l" $((l * l / 20)) 10
    done
done
for bin in "$@"; do
    one "$bin" 4000 800000 1000
done
one "$1" 10000 5000000 100
