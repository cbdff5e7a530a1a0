#!/usr/bin/env bash
# The cost of an accepted event of the event-driven engine against the cost
# of an action of the sweep, in a continuation from a checkpoint, timed as
# whole processes in rounds (a noisy machine's slow spells then hit all
# three runs of a round alike):
#
#   benches/continuation.sh ROUNDS KMC_BINARY SWEEP_BINARY CHECKPOINT T_MAX
#
# Each round runs, one after the other, `resume CHECKPOINT --t-max T_MAX`
# with `--engine sweep` (SWEEP_BINARY), with `--engine kmc` (KMC_BINARY),
# and KMC_BINARY again to one sweep past the checkpoint's time (the fixed
# cost: reading, setting up, writing). The checkpoint's time and counters
# are read from the `run.json` beside it. Prints each round, then the
# medians: the time ratio sweep / kmc (per round), the cost per accepted
# event (kmc time less the fixed cost, over the rolls and translations the
# kmc run made) and per action of the sweep (its time over its actions),
# and their ratio. Needs `bc`.
set -euo pipefail
[ $# -eq 5 ] || { echo "usage: $0 ROUNDS KMC_BINARY SWEEP_BINARY CHECKPOINT T_MAX" >&2; exit 2; }
rounds=$1 kmc=$2 sweep=$3 checkpoint=$4 t_max=$5
source_json="$(dirname "$checkpoint")/run.json"
[ -f "$source_json" ] || { echo "no run.json beside $checkpoint" >&2; exit 2; }
# A counter or field of a pretty-printed run.json (one key per line).
field() { sed -n "s/^ *\"$2\": *\([0-9.]*\).*/\1/p" "$1" | head -n 1; }
t0=$(field "$source_json" time)
t_fixed=$(echo "${t0%.*} + 1" | bc)
# Runs one continuation; prints its wall time in seconds, then the run's
# accepted events (rolls + moves) and actions, each less the checkpoint's.
one() {
    local bin=$1 engine=$2 t=$3 dir start end
    dir=$(mktemp -d)
    start=$(date +%s.%N)
    "$bin" resume "$checkpoint" --t-max "$t" --engine "$engine" -q --out "$dir/o" >/dev/null 2>&1
    end=$(date +%s.%N)
    local json="$dir/o/run.json"
    local events actions
    events=$(echo "$(field "$json" rolls) + $(field "$json" moves) - $(field "$source_json" rolls) - $(field "$source_json" moves)" | bc)
    actions=$(echo "$(field "$json" actions) - $(field "$source_json" actions)" | bc)
    rm -rf "$dir"
    echo "$(echo "$end - $start" | bc -l) $events $actions"
}
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
sweeps=() kmcs=() fixed=() ratios=()
for r in $(seq "$rounds"); do
    read -r s _ sweep_actions <<< "$(one "$sweep" sweep "$t_max")"
    read -r k kmc_events _ <<< "$(one "$kmc" kmc "$t_max")"
    read -r f _ _ <<< "$(one "$kmc" kmc "$t_fixed")"
    ratio=$(echo "$s / $k" | bc -l)
    printf 'round %d: sweep %.1f ms, kmc %.1f ms, kmc to t = %s %.1f ms, sweep/kmc %.2f\n' \
        "$r" "$(echo "$s * 1000" | bc -l)" "$(echo "$k * 1000" | bc -l)" "$t_fixed" \
        "$(echo "$f * 1000" | bc -l)" "$ratio"
    sweeps+=("$s") kmcs+=("$k") fixed+=("$f") ratios+=("$ratio")
done
s=$(printf '%s\n' "${sweeps[@]}" | median)
k=$(printf '%s\n' "${kmcs[@]}" | median)
f=$(printf '%s\n' "${fixed[@]}" | median)
ratio=$(printf '%s\n' "${ratios[@]}" | median)
per_event=$(echo "($k - $f) / $kmc_events * 1000000" | bc -l)
per_action=$(echo "$s / $sweep_actions * 1000000" | bc -l)
printf 'medians over %d rounds: sweep %.1f ms, kmc %.1f ms, fixed %.1f ms; sweep/kmc %.2f\n' \
    "$rounds" "$(echo "$s * 1000" | bc -l)" "$(echo "$k * 1000" | bc -l)" \
    "$(echo "$f * 1000" | bc -l)" "$ratio"
printf 'kmc: %d accepted events, %.3f us each; sweep: %d actions, %.3f us each; ratio %.2f\n' \
    "$kmc_events" "$per_event" "$sweep_actions" "$per_action" "$(echo "$per_event / $per_action" | bc -l)"
