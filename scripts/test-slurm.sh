#!/usr/bin/env bash
# The reproduction as Slurm job arrays, on a real single-node Slurm (docs/cluster.md). Installs
# Debian's slurmctld, slurmd and munge when missing, writes a slurm.conf into a temporary
# folder, starts munged, slurmctld and slurmd itself and stops each by its own pid at the end,
# even when a check fails. Then:
#   case 0: an irregular array (--array=0,1,3) is refused by every task, naming the variables;
#   case 1: a 4-task array of `reproduce table1 --runs 4 --episodes 3` and the dependent
#           `report` give the run files of the unsharded run byte for byte, and its summary
#           (timing aside);
#   case 2: one task cancelled after its first run: the assembly never runs, a report of what
#           is there is partial and names the missing runs; the task resubmitted alone computes
#           just the runs it had not finished (every file written before keeps its bytes and
#           mtime), the runs equal the unsharded run's and the summary is whole;
#   case 3: a sweep as a 2-task array and its assembly (the sweep without a share) gives the
#           unsharded sweep's run files and summary.
# Exits non-zero when a check fails. KEEP_SLURM_TMP=1 keeps the temporary folder.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

say() { echo "test-slurm: $*"; }
fail() {
    echo "test-slurm: FAILED: $*" >&2
    exit 1
}

[ "$(id -u)" -eq 0 ] || fail "needs root: it installs packages and runs slurmd, which starts jobs as their users"

missing=()
for tool in slurmctld slurmd sbatch munged mungekey; do
    command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if [ ${#missing[@]} -gt 0 ]; then
    say "installing slurmctld, slurmd, slurm-client and munge (missing: ${missing[*]})"
    # Without a policy-rc.d, the packages' scripts would start the system's daemons; this test
    # starts its own.
    made_policy=""
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
        chmod +x /usr/sbin/policy-rc.d
        made_policy=1
    fi
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        slurmctld slurmd slurm-client munge
    if [ -n "$made_policy" ]; then rm -f /usr/sbin/policy-rc.d; fi
fi

tmp=$(mktemp -d /tmp/off-nac-slurm.XXXXXX)
chmod 755 "$tmp"
pids=()
names=()
stop_all() {
    local status=$?
    set +e
    if [ ${#pids[@]} -gt 0 ] && [ -n "${SLURM_CONF:-}" ]; then
        # Jobs first (a failed check may leave some), so that no job outlives its slurmd.
        scancel --quiet --full "--user=$(id -un)" 2>/dev/null
        for _ in $(seq 20); do
            [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
            sleep 0.5
        done
    fi
    local i
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        kill -TERM "${pids[i]}" 2>/dev/null
        for _ in $(seq 40); do
            kill -0 "${pids[i]}" 2>/dev/null || break
            sleep 0.25
        done
        if kill -0 "${pids[i]}" 2>/dev/null; then
            say "${names[i]} (pid ${pids[i]}) did not stop; killing it"
            kill -KILL "${pids[i]}" 2>/dev/null
        fi
        wait "${pids[i]}" 2>/dev/null
    done
    if [ "$status" -ne 0 ]; then
        for log in "$tmp"/log/*; do
            [ -f "$log" ] || continue
            echo "--- last lines of $log" >&2
            tail -n 15 "$log" >&2
        done
    fi
    if [ -n "${KEEP_SLURM_TMP:-}" ]; then
        say "kept $tmp"
    else
        rm -rf "$tmp"
    fi
    exit "$status"
}
trap stop_all EXIT
trap 'echo "test-slurm: FAILED at line $LINENO: $BASH_COMMAND" >&2' ERR
trap 'exit 130' INT
trap 'exit 143' TERM

start() {
    local name=$1
    shift
    "$@" >"$tmp/log/$name.out" 2>&1 &
    pids+=($!)
    names+=("$name")
}

wait_for() {
    local what=$1 seconds=$2
    shift 2
    for _ in $(seq $((seconds * 4))); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        sleep 0.25
    done
    fail "$what after $seconds s"
}

# --- the build, once; every job runs this binary.
cargo build --release -p xtask
xtask=$root/target/release/xtask

# --- munge: the key of the machine when it has one, else a fresh one in the folder.
mkdir -p "$tmp/munge" "$tmp/log" "$tmp/state" "$tmp/spool" "$tmp/jobs"
if [ -r /etc/munge/munge.key ]; then
    install -m 600 /etc/munge/munge.key "$tmp/munge/munge.key"
else
    mungekey --create --keyfile="$tmp/munge/munge.key"
    chmod 600 "$tmp/munge/munge.key"
fi
socket=$tmp/munge/munge.socket
start munged munged --foreground --force --socket="$socket" --key-file="$tmp/munge/munge.key" \
    --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/log/munged.log" \
    --seed-file="$tmp/munge/munged.seed"
munge_round_trip() { munge --socket="$socket" --no-input | unmunge --socket="$socket"; }
wait_for "munged is not answering" 20 munge_round_trip

# --- slurm.conf: one node, this machine, as slurmd -C describes it.
host=$(hostname -s)
node=$(slurmd -C | head -n 1)
case $node in
    NodeName=*) ;;
    *) fail "slurmd -C did not describe this node: $node" ;;
esac
port=$((20000 + ($$ % 2000) * 2))
cat >"$tmp/slurm.conf" <<CONF
ClusterName=offnac
SlurmctldHost=$host
SlurmUser=$(id -un)
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool/slurmd-%n
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MinJobAge=600
KillWait=5
SlurmctldTimeout=30
SlurmdTimeout=30
$node State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
start slurmctld slurmctld -D -i -f "$SLURM_CONF"
wait_for "slurmctld is not answering" 30 scontrol ping
start slurmd slurmd -D -f "$SLURM_CONF"
node_idle() { sinfo -h -o %T | grep -qx idle; }
wait_for "the node is not idle" 60 node_idle
say "Slurm $(sinfo -V | cut -d' ' -f2) up: node $host, $(sinfo -h -o %c) CPUs"

# --- helpers
submit() { scripts/slurm/submit.sh --cpus 1 --logs "$tmp/jobs" "$@"; }
job_of() { sed -n "s/^$1=//p"; }
# Waits until none of the jobs is pending or running.
wait_jobs() {
    for _ in $(seq 480); do
        if [ -z "$(squeue -h -j "$(
            IFS=,
            echo "$*"
        )" -o %i 2>/dev/null)" ]; then return 0; fi
        sleep 0.5
    done
    fail "jobs $* still queued after 240 s"
}
# The states of a job (every task of an array), one a line.
states() { scontrol -o show job "$1" | grep -o 'JobState=[A-Z_]*' | cut -d= -f2; }
expect_states() {
    local job=$1 want=$2 count=$3 got
    got=$(states "$job" | sort | uniq -c | awk '{print $2 "x" $1}' | paste -sd' ')
    [ "$got" = "${want}x$count" ] || fail "job $job: states $got, expected $count x $want"
}
# Run files (results, not timing) and their contents.
run_files() { (cd "$1" && find . -name 'run-*.json' -o -name 'run-*.csv' | grep -v timing | sort); }
# A summary's content, timing aside.
results_of() { jq -S 'del(.methods[].seconds)' "$1"; }
# Modification times, sizes and hashes of every run file under $1, one line each, sorted.
snapshot() {
    (cd "$1" && {
        find . -type f -name 'run-*' -printf '%p %T@ %s\n'
        find . -type f -name 'run-*' -exec sha256sum {} +
    } | sort)
}

small=(reproduce table1 --runs 4 --episodes 3 --seed 11)
# Long enough runs that task 2 of case 2 can be cancelled between two of its runs.
longer=(reproduce table1 --runs 4 --episodes 40 --seed 12)

# --- the unsharded run, computed directly.
say "the unsharded run"
"$xtask" "${small[@]}" --jobs 2 --out "$tmp/direct" >"$tmp/direct.log"
"$xtask" "${longer[@]}" --jobs 2 --out "$tmp/direct-longer" >"$tmp/direct-longer.log"
[ "$(run_files "$tmp/direct" | wc -l)" -eq 24 ] || fail "the direct run wrote $(run_files "$tmp/direct" | wc -l) run files, not 3 methods x 4 runs x 2"

# --- case 0: an array that is no regular range is refused by its tasks.
say "case 0: an irregular array is refused"
if sbatch --wait --quiet --chdir="$root" --array=0,1,3 --cpus-per-task=1 \
    --output="$tmp/jobs/irregular-%a.out" scripts/slurm/array.sbatch "$xtask" "${small[@]}" \
    --out "$tmp/irregular" >/dev/null; then
    fail "the tasks of --array=0,1,3 succeeded"
fi
for t in 0 1 3; do
    grep -q "inconsistent Slurm array variables" "$tmp/jobs/irregular-$t.out" ||
        fail "task $t of --array=0,1,3 did not name the inconsistency: $(cat "$tmp/jobs/irregular-$t.out")"
done
[ -z "$(find "$tmp/irregular" -name 'run-*' 2>/dev/null)" ] || fail "a refused task computed runs"

# --- case 1: a 4-task array and the dependent report.
say "case 1: a 4-task array and the dependent report"
ids=$(submit --tasks 4 -- "${small[@]}" --out "$tmp/array")
array=$(job_of array <<<"$ids")
assemble=$(job_of assemble <<<"$ids")
wait_jobs "$array" "$assemble"
expect_states "$array" COMPLETED 4
expect_states "$assemble" COMPLETED 1
for t in 0 1 2 3; do
    log=$tmp/jobs/slurm-off-nac-${array}_$t.out
    first=$(head -n 1 "$log")
    [ "$first" = "shard $((t + 1))/4 from Slurm array task $t of 0-3; 1 jobs from SLURM_CPUS_PER_TASK" ] ||
        fail "task $t's first line is: $first"
done
[ "$(run_files "$tmp/direct")" = "$(run_files "$tmp/array")" ] || fail "the array wrote other run files than the direct run"
while read -r f; do
    cmp -s "$tmp/direct/$f" "$tmp/array/$f" || fail "$f differs between the direct run and the array"
done < <(run_files "$tmp/direct")
diff <(results_of "$tmp/direct/table1/summary.json") <(results_of "$tmp/array/table1/summary.json") ||
    fail "the merged summary differs from the direct run's"
cmp -s "$tmp/direct/table1/summary.md" "$tmp/array/table1/summary.md" || fail "summary.md differs"
[ "$(jq .partial "$tmp/array/table1/summary.json")" = false ] || fail "the merged summary is partial"
for f in "$tmp"/direct/table1/figure5-*.svg; do
    [ -s "$tmp/array/table1/$(basename "$f")" ] || fail "the report drew no $(basename "$f")"
done

# --- case 2: one task cancelled while it runs, then resubmitted alone.
say "case 2: cancel task 2 while it runs, report what is there, resubmit it"
ids=$(submit --tasks 4 --hold -- "${longer[@]}" --out "$tmp/resumed")
array=$(job_of array <<<"$ids")
assemble=$(job_of assemble <<<"$ids")
share_files() { find "$tmp/resumed" -name 'run-002.json' 2>/dev/null | wc -l; }
# Task 2 alone first, cancelled once its first run is written: its other runs are cut short.
scontrol release "${array}_2"
share_started() { [ "$(share_files)" -ge 1 ]; }
wait_for "task 2 wrote no run" 180 share_started
scancel "${array}_2"
wait_jobs "${array}_2"
written=$(share_files)
[ "$written" -lt 3 ] || fail "task 2 finished its three runs before it was cancelled"
scontrol release "${array}_[0-1,3]"
scontrol release "$assemble"
wait_jobs "$array"
got=$(states "$array" | sort | uniq -c | awk '{print $2 "x" $1}' | paste -sd' ')
[ "$got" = "CANCELLEDx1 COMPLETEDx3" ] || fail "array $array: states $got, expected three completed and one cancelled"
# afterok is never satisfied by a cancelled task: the assembly must not run.
reason() { scontrol -o show job "$1" | grep -o 'Reason=[A-Za-z_]*' | cut -d= -f2; }
dependency_never() { [ "$(reason "$assemble")" = DependencyNeverSatisfied ]; }
wait_for "the assembly $assemble is not held for its dependency (reason $(reason "$assemble"))" 30 dependency_never
expect_states "$assemble" PENDING 1
scancel "$assemble"
# A report of what is there, under Slurm, after the array whatever its end.
sbatch --wait --quiet --chdir="$root" --dependency=afterany:"$array" --output="$tmp/jobs/partial.out" \
    scripts/slurm/assemble.sbatch "$xtask" report "$tmp/resumed" >/dev/null ||
    fail "the partial report failed: $(cat "$tmp/jobs/partial.out")"
summary=$tmp/resumed/table1/summary.json
absent=$(for m in off-nac on-nac on-nac-beta0; do
    [ -f "$tmp/resumed/table1/$m/run-002.json" ] || echo "[\"$m\",2]"
done | paste -sd, | sed 's/.*/[&]/')
[ "$(jq .partial "$summary")" = true ] || fail "the report of a cut-short array is not partial"
[ "$(jq -c '.missing' "$summary")" = "$absent" ] ||
    fail "the partial summary names the missing runs as $(jq -c .missing "$summary"), not $absent"
grep -q '^\*\*Partial summary\*\*' "$tmp/resumed/table1/summary.md" || fail "summary.md does not say it is partial"
snapshot "$tmp/resumed" >"$tmp/before"
# Resubmitted alone, the task gets its share explicitly.
ids=$(submit --tasks 4 --only 2 -- "${longer[@]}" --out "$tmp/resumed")
again=$(job_of array <<<"$ids")
assemble=$(job_of assemble <<<"$ids")
wait_jobs "$again" "$assemble"
expect_states "$again" COMPLETED 1
expect_states "$assemble" COMPLETED 1
log=$tmp/jobs/slurm-off-nac-${again}_2.out
[ "$(head -n 1 "$log")" = "1 jobs from SLURM_CPUS_PER_TASK" ] || fail "the resubmitted task's first line is: $(head -n 1 "$log")"
grep -q "shard 3/4" "$log" || fail "the resubmitted task did not run share 3/4"
snapshot "$tmp/resumed" >"$tmp/after"
changed=$(comm -23 "$tmp/before" "$tmp/after")
[ -z "$changed" ] || fail "files written before the resubmission changed (recomputed): $changed"
[ "$(run_files "$tmp/direct-longer")" = "$(run_files "$tmp/resumed")" ] || fail "runs are missing after the resubmission"
while read -r f; do
    cmp -s "$tmp/direct-longer/$f" "$tmp/resumed/$f" || fail "$f differs from the direct run after the resubmission"
done < <(run_files "$tmp/direct-longer")
[ "$(jq .partial "$summary")" = false ] || fail "the summary is still partial"
[ "$(jq -c .missing "$summary")" = '[]' ] || fail "the summary still names missing runs"
diff <(results_of "$tmp/direct-longer/table1/summary.json") <(results_of "$summary") ||
    fail "the summary after the resubmission differs from the direct run's"
[ -z "$(find "$tmp/resumed" -name '*.tmp-*' -o -name '*.unreadable-*')" ] || fail "temporary or moved-aside files remain"
say "case 2: task 2 had written $written of its 3 runs when cancelled; the resubmission computed $((3 - written))"

# --- case 3: a sweep as a 2-task array; the assembly is the sweep itself.
say "case 3: a sweep as a 2-task array"
sweep=(sweep --runs 2 --episodes 2 --seed 13)
"$xtask" "${sweep[@]}" --jobs 2 --out "$tmp/sweep-direct" >"$tmp/sweep-direct.log"
ids=$(submit --tasks 2 -- "${sweep[@]}" --out "$tmp/sweep-array")
array=$(job_of array <<<"$ids")
assemble=$(job_of assemble <<<"$ids")
wait_jobs "$array" "$assemble"
expect_states "$array" COMPLETED 2
expect_states "$assemble" COMPLETED 1
for t in 0 1; do
    grep -q "^share $((t + 1))/2 done; run the sweep without a share" "$tmp/jobs/slurm-off-nac-${array}_$t.out" ||
        fail "sweep task $t did not leave the summary to the assembly"
done
[ "$(run_files "$tmp/sweep-direct" | wc -l)" -eq 96 ] || fail "the direct sweep wrote $(run_files "$tmp/sweep-direct" | wc -l) run files, not 24 settings x 2 runs x 2"
[ "$(run_files "$tmp/sweep-direct")" = "$(run_files "$tmp/sweep-array")" ] || fail "the sweep array wrote other run files"
while read -r f; do
    cmp -s "$tmp/sweep-direct/$f" "$tmp/sweep-array/$f" || fail "$f differs between the direct sweep and the array"
done < <(run_files "$tmp/sweep-direct")
cmp -s "$tmp/sweep-direct/sweep/summary.md" "$tmp/sweep-array/sweep/summary.md" ||
    fail "the sweep's summary differs: $(diff "$tmp/sweep-direct/sweep/summary.md" "$tmp/sweep-array/sweep/summary.md")"

say "every check passed"
