#!/usr/bin/env bash
# A scan run by a real Slurm scheduler and by GNU parallel merges to the same
# bytes as the same scan run in one process and as shards.
#
# Installs Debian's slurm-wlm, munge and parallel (apt-get), starts munged,
# slurmctld and slurmd for one node on 127.0.0.1 with a minimal slurm.conf in
# a scratch folder, submits the array script that `cellagg scan --slurm`
# writes (4 tasks, at most 2 at once), waits for it, merges, and compares
# scan.csv byte for byte. It stops its daemons and removes its scratch
# folder on exit. Needs root (apt-get, daemons); skipped otherwise.
#
#   bash tests/slurm/scan.sh            # uses target/release/cellagg
#   CELLAGG=/path/to/cellagg bash tests/slurm/scan.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
name="slurm-scan"

if [ "$(id -u)" -ne 0 ]; then
    echo "$name: skipped: needs root (it installs slurm-wlm, munge and parallel with apt-get and starts munged, slurmctld and slurmd)"
    exit 0
fi

if ! dpkg -s slurm-wlm munge parallel >/dev/null 2>&1; then
    echo "$name: installing slurm-wlm, munge and parallel"
    # Keep the packages from starting their own daemons.
    policy=/usr/sbin/policy-rc.d
    own_policy=no
    if [ ! -e "$policy" ]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy"
        chmod 755 "$policy"
        own_policy=yes
    fi
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurm-wlm munge parallel >/dev/null
    [ "$own_policy" = yes ] && rm -f "$policy"
fi

bin="${CELLAGG:-target/release/cellagg}"
[ -x "$bin" ] || cargo build --release --locked
bin="$(readlink -f "$bin")"

work="$(mktemp -d /tmp/cellagg-slurm.XXXXXX)"
chmod 755 "$work"
pids=()
cleanup() {
    local status=$?
    for pid in "${pids[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        wait "$pid" 2>/dev/null || true
    done
    if [ "$status" -eq 0 ]; then
        rm -rf "$work"
    else
        echo "$name: FAILED; daemon logs and outputs are kept in $work" >&2
        tail -n 20 "$work"/*.log 2>/dev/null >&2 || true
    fi
}
trap cleanup EXIT

# --- the scan: 2 points x 2 tasks of 2 replicas, about 1-2 s per task ---
spec="$work/spec.toml"
cat >"$spec" <<'EOF'
replicas = 4
replicas_per_task = 2
seed = 3
samples = "lin:10000"
[params]
L = 80
n0 = 800
t_max = 300000
[axes]
beta = [0.01, 0.05]
EOF
tasks=4

passed=0
check() { # check NAME FILE1 FILE2: the two files are byte-identical
    if cmp "$2" "$3"; then
        echo "$name: $1: same bytes"
        passed=$((passed + 1))
    else
        echo "$name: $1: $2 and $3 differ" >&2
        exit 1
    fi
}

# One process.
"$bin" scan "$spec" --out "$work/local" --threads 2 -q
"$bin" scan "$work/local" --merge
# Two shards at once.
"$bin" scan "$spec" --out "$work/shards" --shard 0/2 --threads 1 -q &
shard=$!
"$bin" scan "$spec" --out "$work/shards" --shard 1/2 --threads 1 -q
wait "$shard"
"$bin" scan "$work/shards" --merge
check "shards" "$work/local/scan.csv" "$work/shards/scan.csv"
# GNU parallel, one task per job, two at once.
parallel --will-cite -j 2 "$bin" scan "$spec" --out "$work/parallel" --task {} --threads 1 -q \
    ::: $(seq 0 $((tasks - 1)))
"$bin" scan "$work/parallel" --merge
check "GNU parallel" "$work/local/scan.csv" "$work/parallel/scan.csv"

# --- a one-node Slurm cluster on 127.0.0.1 ---
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
chmod 600 "$work/munge.key"
munged -F -f --socket="$work/munge.sock" --key-file="$work/munge.key" \
    --log-file="$work/munged.log" --pid-file="$work/munged.pid" \
    --seed-file="$work/munged.seed" >"$work/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$work/munge.sock" ] && break; sleep 0.1; done

node="$(slurmd -C | head -n 1)"
host="$(hostname -s)"
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=cellaggtest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge.sock
CredType=cred/munge
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" >>"$work/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >>"$work/slurmd.log" 2>&1 &
pids+=($!)
started=$(date +%s)
until sinfo -h -o '%T' 2>/dev/null | grep -qx idle; do
    if [ $(($(date +%s) - started)) -gt 60 ]; then
        echo "$name: the Slurm node did not come up in 60 s" >&2
        exit 1
    fi
    sleep 0.5
done
echo "$name: slurm is up after $(($(date +%s) - started)) s"

# --- the generated array script ---
"$bin" scan "$spec" --out "$work/slurm" --slurm --throttle 2 --threads 1 --measure 1
grep -q -- "--array=0-$((tasks - 1))%2" "$work/slurm/scan.sbatch"
(cd "$work/slurm" && timeout 600 sbatch --wait scan.sbatch)
"$bin" scan "$work/slurm" --merge
check "Slurm array" "$work/local/scan.csv" "$work/slurm/scan.csv"

# One log per task, each naming its task.
for i in $(seq 0 $((tasks - 1))); do
    grep -q "^task $i (" "$work/slurm/logs/task-$i.log"
done
echo "$name: one log per task"
passed=$((passed + 1))

# Two tasks ran at once, never more: the runs' [start, end) intervals in
# every task.json.
most=$(for f in "$work"/slurm/tasks/task-*/task.json; do
    awk -F': ' '/"started_unix"/ { s = $2 + 0 }
        /"ended_unix"/ { printf "%.3f %.3f\n", s, $2 + 0 }' "$f"
done | awk '{ s[NR] = $1; e[NR] = $2 }
    END { most = 0
          for (i = 1; i <= NR; i++) { n = 0
              for (j = 1; j <= NR; j++) if (s[j] <= s[i] && s[i] < e[j]) n++
              if (n > most) most = n }
          print most }')
if [ "$most" -ne 2 ]; then
    echo "$name: at most $most tasks ran at once, expected 2 (the throttle)" >&2
    exit 1
fi
echo "$name: 2 tasks ran at once, never more"
passed=$((passed + 1))
echo "$name: $passed passed, 0 failed"
