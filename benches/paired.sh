#!/usr/bin/env bash
# Paired whole-process timing of two cellagg binaries on a noisy machine:
# the two run in turn, one process each, round after round, and the ratio
# OLD/NEW is taken per round, so a slow spell of the machine hits both.
#
#   benches/paired.sh ROUNDS NEW_BINARY OLD_BINARY -- NEW_ARGS... [-- OLD_ARGS...]
#
# OLD_ARGS default to NEW_ARGS. Every run writes into a fresh temporary
# folder passed as `--out`. Prints each round, then the median and the
# quartiles of the ratio.
#
# With TOGETHER=1 the two runs of a round start at once, one per core (a
# machine of two or more): a slow spell of the machine, which can last
# seconds, then hits both alike. Both may resume from the same checkpoint
# (their reads share its folder's lock). For runs bound by memory
# latency the two share the caches and the memory bus; compare ratios
# from one mode only.
set -euo pipefail
rounds=$1 new=$2 old=$3
shift 3
[ "${1:-}" = "--" ] || { echo "usage: $0 ROUNDS NEW OLD -- NEW_ARGS... [-- OLD_ARGS...]" >&2; exit 2; }
shift
new_args=() old_args=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do new_args+=("$1"); shift; done
if [ $# -gt 0 ]; then shift; old_args=("$@"); else old_args=("${new_args[@]}"); fi
one() {
    local bin=$1 dir start end
    shift
    dir=$(mktemp -d)
    start=$(date +%s.%N)
    "$bin" "$@" --out "$dir/o" >/dev/null 2>&1
    end=$(date +%s.%N)
    rm -rf "$dir"
    echo "$end - $start" | bc -l
}
one "$new" "${new_args[@]}" >/dev/null
one "$old" "${old_args[@]}" >/dev/null
ratios=()
for r in $(seq "$rounds"); do
    if [ "${TOGETHER:-0}" = 1 ]; then
        times=$(mktemp)
        one "$new" "${new_args[@]}" > "$times.new" &
        one "$old" "${old_args[@]}" > "$times.old" &
        wait
        a=$(cat "$times.new") b=$(cat "$times.old")
        rm -f "$times" "$times.new" "$times.old"
    else
        a=$(one "$new" "${new_args[@]}")
        b=$(one "$old" "${old_args[@]}")
    fi
    ratio=$(echo "$b / $a" | bc -l)
    printf 'round %d: new %.1f ms, old %.1f ms, old/new %.2f\n' "$r" "$(echo "$a * 1000" | bc -l)" "$(echo "$b * 1000" | bc -l)" "$ratio"
    ratios+=("$ratio")
done
printf '%s\n' "${ratios[@]}" | sort -g | awk '{v[NR] = $1} END {
    n = NR
    printf "old/new over %d rounds: median %.2f, quartiles %.2f to %.2f\n", n, v[int((n + 1) / 2)], v[int((n + 3) / 4)], v[int((3 * n + 1) / 4)]
}'
