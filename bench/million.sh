#!/usr/bin/env bash
# A million Monte Carlo encounters through a Dask cluster of CLI processes on this host, as a
# user runs it (docs/performance.md "A million encounters"): `dask scheduler`, two `dask worker
# --nthreads 1 --no-nanny`, `montecarlo --scheduler`. One worker is SIGKILLed at KILL_AT_S and a
# fresh one started in its place; the report's `cluster` section counts what the scheduler reran.
# Every 30 s the resident memory of the client and of each worker goes to OUT/memory.tsv.
#
#   bash bench/million.sh [N] [OUT]        (from the repository root, after `make build`)
#
# Then `python bench/million_check.py OUT` flies the first 10,000 of the same encounters
# in-process and compares them with the cluster's per-encounter results.
set -eo pipefail  # not -u: colcon's setup scripts read unset variables
N=${1:-1000000}
OUT=${2:-results/mc_1m}
KILL_AT_S=${KILL_AT_S:-900}
SEED=${SEED:-7}
cd "$(dirname "$0")/.."
source .venv/bin/activate && source install/setup.bash
mkdir -p "$OUT"
export DASK_DISTRIBUTED__WORKER__DAEMON=False
pids=()
# the workers first: a worker whose scheduler is gone waits for it before it exits
cleanup() { for ((i=${#pids[@]}-1; i>=0; i--)); do kill "${pids[i]}" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
dask scheduler --host 127.0.0.1 --port 8786 --no-dashboard > "$OUT/scheduler.log" 2>&1 & pids+=($!)
sleep 5
worker() { dask worker tcp://127.0.0.1:8786 --nthreads 1 --no-nanny --no-dashboard --name "$1" > "$OUT/$1.log" 2>&1 & }
worker w0; pids+=($!); w0=$!
worker w1; pids+=($!)
sleep 5
start=$(date +%s)
/usr/bin/time -v python -m uav_fuzzy_sim.montecarlo --generate "$N" --seed "$SEED" --controller fuzzy \
    --profile agile --scheduler tcp://127.0.0.1:8786 --chunk 1000 --no-plot --quiet --out "$OUT" \
    > "$OUT/montecarlo.log" 2> "$OUT/time.log" & client=$!
printf 't_s\tclient_mib\tworkers_mib\n' > "$OUT/memory.tsv"
killed=0
while kill -0 "$client" 2>/dev/null; do
    sleep 30
    t=$(( $(date +%s) - start ))
    py=$(pgrep -P "$client" | head -1 || true)  # the python under /usr/bin/time
    cmib=$( [ -n "$py" ] && awk '/VmRSS/ {print int($2/1024)}' /proc/"$py"/status 2>/dev/null || echo -)
    wmib=$(for p in $(pgrep -f "dask worker"); do awk '/VmRSS/ {printf "%d ", $2/1024}' /proc/"$p"/status 2>/dev/null; done)
    printf '%s\t%s\t%s\n' "$t" "$cmib" "$wmib" >> "$OUT/memory.tsv"
    if [ "$killed" = 0 ] && [ "$t" -ge "$KILL_AT_S" ]; then
        kill -9 "$w0"; killed=1
        echo "t=${t}s: SIGKILL worker w0 (pid $w0), worker w2 started" >> "$OUT/events.log"
        worker w2; pids+=($!)
    fi
done
rc=0; wait "$client" || rc=$?
echo "montecarlo exit $rc, $(( $(date +%s) - start )) s end to end" | tee -a "$OUT/events.log"
exit $rc
