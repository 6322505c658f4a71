#!/usr/bin/env bash
# The Slurm path run end to end on a real, one-node Slurm started here:
#
#   1. start munged, slurmctld and slurmd for this host (a private
#      slurm.conf, state and spool folders, ports of its own);
#   2. bake SCENE once with `ivg bake` (the reference bytes);
#   3. deploy/slurm/submit.sh SCENE 3 OUT: a 3-task array and the merge job;
#   4. requeue one array task while it runs (Slurm sends it SIGTERM: it
#      writes its checkpoint and exits 143; the requeued task resumes);
#   5. check that every merged grid file is byte-identical to the plain
#      bake's, that the requeued task resumed from its checkpoint, and that
#      its shard file is byte-identical to the same shard baked without
#      interruption.
#
#   deploy/slurm-e2e.sh [SCENE [ivg bake arguments...]]
#
# IVG names the ivg binary (default: $CARGO_TARGET_DIR/debug/ivg, else
# target/debug/ivg). SLURM_E2E_TIMEOUT bounds the whole run (seconds,
# default 900). Without root or apt-get (Slurm cannot be installed) it
# skips, saying so; with IVG_REQUIRE_SLURM=1 (CI) a skip is a failure.
# Prints the timings of each step.
set -euo pipefail
cd "$(dirname "$0")/.."

if [[ -z ${SLURM_E2E_INNER:-} ]]; then
    exec timeout --kill-after=30 "${SLURM_E2E_TIMEOUT:-900}" \
        env SLURM_E2E_INNER=1 bash "$0" "$@"
fi

skip() {
    echo "slurm-e2e: skipped: $*"
    if [[ -n ${IVG_REQUIRE_SLURM:-} ]]; then
        echo "slurm-e2e: IVG_REQUIRE_SLURM is set: a skip fails" >&2
        exit 1
    fi
    exit 0
}

[[ $(id -u) == 0 ]] || skip "not root (slurmctld and slurmd run as root here)"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    command -v apt-get >/dev/null || skip "Slurm is not installed and there is no apt-get"
    echo "== installing slurm-wlm and munge"
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge
fi

default_ivg="${CARGO_TARGET_DIR:-target}/debug/ivg"
ivg=$(realpath "${IVG:-$default_ivg}")
[[ -x $ivg ]] || { echo "slurm-e2e: no ivg binary at $ivg (build it first, or set IVG)" >&2; exit 1; }
scene=$(realpath "${1:-assets/scenes/slurm-e2e.toml}")
shift || true
bake_args=("$@")
if [[ ${#bake_args[@]} -eq 0 ]]; then
    # 1024 paths a vertex: a task runs a few seconds on one core, long
    # enough to be requeued after its first checkpoint and before its end.
    bake_args=(--samples 1024 --seed 7 --checkpoint-every 0 --checkpoint-vertices 24)
fi

work=$(mktemp -d /tmp/ivg-slurm-e2e.XXXXXX)
host=$(hostname -s)
# Ports of its own, so that a site's Slurm on this machine is not disturbed.
ctld_port=${SLURM_E2E_PORT:-26817}
export SLURM_CONF="$work/slurm.conf"
# shellcheck disable=SC2317 # run by the EXIT trap
cleanup() {
    local rc=$?
    if [[ -f $work/slurmctld.pid ]]; then
        scancel --quiet --user=root 2>/dev/null || true
    fi
    local pids=()
    for f in "$work/slurmd.pid" "$work/slurmctld.pid"; do
        if [[ -f $f ]]; then pids+=("$(cat "$f")"); fi
    done
    if [[ ${#pids[@]} -gt 0 ]]; then
        kill "${pids[@]}" 2>/dev/null || true
        # They write their state as they stop: wait before removing it.
        for _ in $(seq 100); do
            kill -0 "${pids[@]}" 2>/dev/null || break
            sleep 0.1
        done
    fi
    if [[ $rc -ne 0 ]]; then
        for log in "$work"/slurmctld.log "$work"/slurmd.log "$work"/out/logs/*.log; do
            if [[ -f $log ]]; then echo "---- $log"; tail -n 40 "$log"; fi
        done
    fi
    rm -rf "$work" || true
    exit "$rc"
}
trap cleanup EXIT

now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

echo "== munged"
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
if [[ ! -s /etc/munge/munge.key ]]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
fi
if ! munge -n >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged
fi
munge -n | unmunge >/dev/null

echo "== slurmctld and slurmd on $host (CPUs=2, port $ctld_port)"
mkdir -p "$work/state" "$work/spool"
cat > "$SLURM_CONF" <<EOF
ClusterName=ivg-e2e
SlurmctldHost=$host
SlurmctldPort=$ctld_port
SlurmdPort=$((ctld_port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
JobRequeue=1
KillWait=20
MinJobAge=600
NodeName=$host CPUs=2 State=UNKNOWN
PartitionName=e2e Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
t_start=$(now)
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do
    if sinfo -h -o %T 2>/dev/null | grep -qE '^idle'; then break; fi
    sleep 1
done
sinfo -h -o '%P %D %T %c' | tee "$work/sinfo.txt"
grep -q idle "$work/sinfo.txt" || { echo "slurm-e2e: the node did not come up" >&2; exit 1; }
echo "slurm up in $(since "$t_start") s"

echo "== plain bake (reference bytes)"
t=$(now)
"$ivg" bake "$scene" -o "$work/plain" "${bake_args[@]}" > "$work/plain.log"
echo "plain bake: $(since "$t") s"

echo "== submit.sh: 3-task array and the merge job"
t_submit=$(now)
submitted=$(IVG="$ivg" SBATCH_ARGS="--cpus-per-task=1" \
    deploy/slurm/submit.sh "$scene" 3 "$work/out" "${bake_args[@]}")
echo "$submitted"
array=$(sed -n 's/^bake array job \([0-9]*\) .*/\1/p' <<< "$submitted")
merge=$(sed -n 's/.*merge job \([0-9]*\)$/\1/p' <<< "$submitted")
[[ -n $array && -n $merge ]] || { echo "slurm-e2e: cannot read the job ids" >&2; exit 1; }

state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1; }

echo "== requeue task 2 while it runs, once its checkpoint holds vertices"
victim="${array}_2"
ckpt="$work/out/shards/shard-2-of-3.checkpoint"
for _ in $(seq 600); do
    if [[ $(state "$victim") == RUNNING && -s $ckpt ]]; then break; fi
    if [[ -f $work/out/shards/shard-2-of-3.ivgshard ]]; then
        echo "slurm-e2e: task 2 finished before it could be requeued: give a slower bake" >&2
        exit 1
    fi
    sleep 0.2
done
[[ -s $ckpt ]] || { echo "slurm-e2e: task 2 never checkpointed" >&2; exit 1; }
t_requeue=$(now)
scontrol requeue "$victim"
echo "requeued $victim at $(since "$t_submit") s after submission"
# Slurm holds a requeued job back for a while (its BeginTime, about two
# minutes here); a site's operator would wait, the test makes it eligible.
for _ in $(seq 100); do
    [[ $(state "$victim") == PENDING ]] && break
    sleep 0.1
done
scontrol update JobId="$victim" StartTime=now

echo "== wait for the merge job $merge"
for _ in $(seq 1200); do
    s=$(state "$merge")
    case $s in
        COMPLETED) break ;;
        FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY)
            echo "slurm-e2e: merge job $merge: $s" >&2; exit 1 ;;
    esac
    sleep 0.5
done
[[ $(state "$merge") == COMPLETED ]] || { echo "slurm-e2e: merge job $merge did not complete" >&2; exit 1; }
echo "array + merge: $(since "$t_submit") s from submission ($(since "$t_requeue") s after the requeue)"

echo "== checks"
status=0
logs=("$work"/out/logs/bake-"${array}"_2.log)
if grep -q "stopped by SIGTERM: checkpoint" "${logs[@]}"; then
    grep -h "stopped by SIGTERM" "${logs[@]}"
else
    echo "FAIL: the requeued task did not say it kept its checkpoint"; status=1
fi
if grep -q "^resumed [0-9]* of [0-9]* vertices from" "${logs[@]}"; then
    grep -h "^resumed" "${logs[@]}"
else
    echo "FAIL: the requeued task did not resume from its checkpoint"; status=1
fi
n=0
for f in "$work"/plain/*.exr; do
    g="$work/out/grids/$(basename "$f")"
    if cmp -s "$f" "$g"; then n=$((n + 1)); else echo "FAIL: $(basename "$f") differs from the plain bake"; status=1; fi
done
[[ $n -gt 0 ]] || { echo "FAIL: no grid files compared"; status=1; }
[[ $(find "$work/out/grids" -name '*.exr' | wc -l) == "$(find "$work/plain" -name '*.exr' | wc -l)" ]] \
    || { echo "FAIL: the merge wrote another number of grid files"; status=1; }
echo "merged grid files identical to one ivg bake: $n"
"$ivg" bake "$scene" --shard 2/3 -o "$work/direct" "${bake_args[@]}" > "$work/direct.log"
if cmp -s "$work/direct/shard-2-of-3.ivgshard" "$work/out/shards/shard-2-of-3.ivgshard"; then
    echo "resumed shard 2/3 identical to one uninterrupted: yes"
else
    echo "FAIL: the resumed shard differs from an uninterrupted one"; status=1
fi
[[ ! -e $ckpt ]] || { echo "FAIL: the checkpoint was left behind"; status=1; }
echo "slurm-e2e: $([[ $status == 0 ]] && echo passed || echo FAILED) in $(since "$t_start") s"
exit "$status"
