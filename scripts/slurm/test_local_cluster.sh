#!/usr/bin/env bash
# End-to-end check of the Slurm scripts on a throw-away single-node Slurm cluster on this
# machine. Installs Debian's slurm-wlm and munge, starts munged, slurmctld and slurmd as
# root with their configuration, state and sockets in a temporary folder (nothing under
# /etc is changed), submits a 6-task generate array (more tasks than cores) plus the
# dependent merge with submit.sh, and checks that the merged dataset validates and equals
# a single-process `morphgen generate` of the same campaign (every column but
# wall_time_s, the card, the statistics). Two tasks start from the states a killed task
# leaves behind, so the array also exercises --resume. The daemons it started are stopped
# on exit; it exits non-zero on any failure.
#
#   sudo scripts/slurm/test_local_cluster.sh [path/to/morphgen]   # default target/release/morphgen
#
# Environment: KEEP=1 keeps the temporary folder; TIMEOUT (seconds for the jobs, default 600).
# Needs root, apt (Debian/Ubuntu), $MORPHGEN_PYTHON (default python3) with pyarrow. Builds nothing. Not part of
# `cargo test` (it installs packages).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
here=$repo/scripts/slurm
BIN=${1:-$repo/target/release/morphgen}
TIMEOUT=${TIMEOUT:-600}
TASKS=6
t_start=$SECONDS

say() { printf '[%4ds] %s\n' $((SECONDS - t_start)) "$*"; }
die() {
  printf '[%4ds] FAIL: %s\n' $((SECONDS - t_start)) "$*" >&2
  exit 1
}

[[ $(id -u) == 0 ]] || die "run as root (it installs packages and starts slurmctld/slurmd as root)"
[[ -x $BIN ]] || die "morphgen binary $BIN not found or not executable (cargo build --release, or pass its path)"
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
py="${MORPHGEN_PYTHON:-python3}"
"$py" -c 'import pyarrow' 2>/dev/null || die "$py with pyarrow is needed (set MORPHGEN_PYTHON to .venv/bin/python, made by scripts/test)"

WORK=$(mktemp -d /tmp/morphgen-slurm.XXXXXX)
chmod 755 "$WORK"
pids=()
jobs_submitted=()
ok=0

cleanup() {
  local rc=$?
  set +e
  if ((${#jobs_submitted[@]})) && [[ -n ${SLURM_CONF:-} ]]; then
    local joblist
    joblist=$(IFS=,; echo "${jobs_submitted[*]}")
    scancel "${jobs_submitted[@]}" 2>/dev/null
    for _ in $(seq 1 20); do
      [[ -z $(squeue -h -j "$joblist" 2>/dev/null) ]] && break
      sleep 0.5
    done
  fi
  # Stop what this script started, newest first, by process id.
  for ((k = ${#pids[@]} - 1; k >= 0; k--)); do
    kill "${pids[k]}" 2>/dev/null
  done
  for p in "${pids[@]}"; do
    for _ in $(seq 1 50); do
      kill -0 "$p" 2>/dev/null || break
      sleep 0.1
    done
    kill -9 "$p" 2>/dev/null
    wait "$p" 2>/dev/null
  done
  if ((rc != 0 || ok == 0)); then
    echo "---- logs (kept in $WORK) ----" >&2
    for f in "$WORK"/log/*.log "$WORK"/run/logs/*.out; do
      [[ -f $f ]] && { echo "== $f" >&2; tail -n 25 "$f" >&2; }
    done
    ((rc == 0)) && rc=1
  elif [[ ${KEEP:-0} != 1 ]]; then
    rm -rf "$WORK"
  else
    echo "kept $WORK"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# ---- packages ----------------------------------------------------------------------
say "installing slurm-wlm and munge (apt-get)"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >"$WORK/apt.log" 2>&1 || die "apt-get update failed: $(tail -n 5 "$WORK/apt.log")"
apt-get install -y -qq slurm-wlm munge >>"$WORK/apt.log" 2>&1 ||
  die "apt-get install slurm-wlm munge failed: $(tail -n 5 "$WORK/apt.log")"
say "installed: $(slurmd -V), $(munged -V 2>&1 | head -n 1)"
# Debian's postinst may start the packaged services (where an init system runs); this
# script uses its own daemons on their own socket and ports and leaves those alone.

mkdir -p "$WORK"/{etc,log,state,spool,munge,run}
chmod 711 "$WORK/munge"

# ---- munge -------------------------------------------------------------------------
key=$WORK/munge/munge.key
if command -v mungekey >/dev/null; then
  mungekey --create --keyfile="$key" --force >/dev/null
else
  dd if=/dev/urandom of="$key" bs=1 count=1024 status=none
fi
chmod 400 "$key"
sock=$WORK/munge/munge.socket
munged --foreground --force --key-file="$key" --socket="$sock" --pid-file="$WORK/munge/munged.pid" \
  --log-file="$WORK/log/munged.log" --seed-file="$WORK/munge/munge.seed" >>"$WORK/log/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 50); do
  [[ -S $sock ]] && break
  sleep 0.1
done
[[ -S $sock ]] || die "munged did not create its socket $sock"
munge --socket="$sock" -n | unmunge --socket="$sock" >/dev/null || die "munge/unmunge round trip failed"
say "munged running (pid ${pids[-1]}, socket $sock)"

# ---- slurm.conf --------------------------------------------------------------------
host=$(hostname -s)
node=$(slurmd -C | head -n 1)
[[ $node == NodeName=* ]] || die "slurmd -C printed no node line: $node"
cores=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node")
export SLURM_CONF=$WORK/etc/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=morphgen-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=26817
SlurmdPort=26818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$WORK/log/jobcomp.log
DependencyParameters=kill_invalid_depend
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
MinJobAge=900
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
say "slurm.conf in $SLURM_CONF; node: $node"

# ---- daemons -----------------------------------------------------------------------
slurmctld -D -i >"$WORK/log/slurmctld.stdout" 2>&1 &
pids+=($!)
slurmd -D >"$WORK/log/slurmd.stdout" 2>&1 &
pids+=($!)
state=
for _ in $(seq 1 120); do
  for p in "${pids[@]}"; do
    kill -0 "$p" 2>/dev/null || die "a daemon (pid $p) exited: $(tail -n 5 "$WORK"/log/*.stdout "$WORK"/log/slurm*.log 2>/dev/null)"
  done
  state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
  [[ $state == idle ]] && break
  sleep 0.5
done
[[ $state == idle ]] || die "node $host is not idle after 60 s (state '${state:-none}')"
say "single-node cluster up: node $host idle, $cores CPUs, $TASKS tasks to run"

# ---- campaign and two crashed tasks ------------------------------------------------
run=$WORK/run
campaign=$WORK/strip.toml
cat >"$campaign" <<'TOML'
[campaign]
scene = "lce_strip"
samples = 40
seed = 11
design = "lhs"
shard_rows = 4

[sample."material.t_ni"]
dist = "uniform"
low = "60 degC"
high = "100 degC"

[sample."material.c"]
dist = "log_uniform"
low = "2 K"
high = "20 K"

[outputs]
scalars = ["lambda_par_end"]
curves = [{ name = "strip", columns = ["T", "lambda_par"], points = 12 }]
TOML
# 10 shard files over 6 tasks. Task 1 (shard files 1 and 7) killed after its first shard:
"$BIN" generate "$campaign" --out "$run/shard-1" --shard "1/$TASKS" --quiet >/dev/null
"$py" - "$run/shard-1" <<'PY'
import json, os, sys
d = sys.argv[1]
m = json.load(open(os.path.join(d, "manifest.json")))
last = m["shards"].pop()
m["complete"] = False
os.remove(os.path.join(d, last["file"]))
open(os.path.join(d, last["file"] + ".tmp"), "wb").write(b"half a shard")
json.dump(m, open(os.path.join(d, "manifest.json"), "w"), indent=2)
PY
# Task 4 killed before it wrote its first manifest (folder, campaign copy, temp file).
mkdir -p "$run/shard-4/shards"
cp "$campaign" "$run/shard-4/campaign.toml"
echo partial >"$run/shard-4/shards/part-00004.parquet.tmp"
say "campaign $campaign (40 samples, 10 shard files); tasks 1 and 4 pre-seeded as killed"

# ---- submit ------------------------------------------------------------------------
t_submit=$SECONDS
sub=$(MORPHGEN=$BIN CPUS_PER_TASK=1 "$here/submit.sh" "$campaign" "$run" "$TASKS" --time=00:10:00) ||
  die "submit.sh failed: $sub"
echo "$sub"
array_job=$(sed -n 's/^ARRAY_JOB=//p' <<<"$sub")
merge_job=$(sed -n 's/^MERGE_JOB=//p' <<<"$sub")
[[ -n $array_job && -n $merge_job ]] || die "submit.sh printed no job ids"
jobs_submitted=("$array_job" "$merge_job")
say "submitted array job $array_job ($TASKS tasks) and merge job $merge_job (afterok:$array_job)"

max_running=0
while :; do
  q=$(squeue -h -j "$array_job,$merge_job" -o '%i %T' 2>/dev/null || true)
  [[ -z $q ]] && break
  running=$(grep -c ' RUNNING' <<<"$q" || true)
  ((running > max_running)) && max_running=$running
  ((SECONDS - t_submit > TIMEOUT)) && die "jobs not finished after $TIMEOUT s: $(tr '\n' ';' <<<"$q")"
  sleep 1
done
t_jobs=$((SECONDS - t_submit))
say "all jobs left the queue after ${t_jobs} s (at most $max_running running at once)"

# Every array task and the merge must have COMPLETED with exit code 0:0.
states=$(scontrol -o show job "$array_job"; scontrol -o show job "$merge_job")
n_done=0
while read -r line; do
  [[ -z $line ]] && continue
  id=$(grep -o 'JobId=[0-9]*' <<<"$line" | head -n 1)
  task=$(grep -o 'ArrayTaskId=[0-9]*' <<<"$line" || echo "merge")
  st=$(grep -o 'JobState=[A-Z_]*' <<<"$line")
  ec=$(grep -o ' ExitCode=[0-9:]*' <<<"$line")
  echo "  $id $task $st$ec"
  [[ $st == JobState=COMPLETED && $ec == ' ExitCode=0:0' ]] || die "$id ($task) did not complete: $st$ec"
  n_done=$((n_done + 1))
done <<<"$states"
((n_done == TASKS + 1)) || die "expected $((TASKS + 1)) finished jobs, scontrol shows $n_done"

grep -q "1 shards reused" "$run/logs/generate-${array_job}_1.out" ||
  die "task 1 did not resume its folder: $(cat "$run/logs/generate-${array_job}_1.out")"
grep -q "clearing them" "$run/logs/generate-${array_job}_4.out" ||
  die "task 4 did not clear its leftovers: $(cat "$run/logs/generate-${array_job}_4.out")"
[[ ! -e $run/shard-1/shards/part-00007.parquet.tmp ]] || die "task 1 left its temporary file"
echo "  task 1: $(tail -n 1 "$run/logs/generate-${array_job}_1.out")"
echo "  merge:  $(tr '\n' ' ' <"$run"/logs/merge-"$merge_job".out)"

# ---- a repeated task ---------------------------------------------------------------
# Rerunning one index (a requeue or a manual resubmit) reuses its finished shards and
# changes no shard file. N must then be given (the array holds one task only); without
# it the task refuses to guess.
sums_before=$(cd "$run/shard-2" && sha256sum shards/*.parquet manifest.json)
wait_job() {
  local t0=$SECONDS
  while [[ -n $(squeue -h -j "$1" 2>/dev/null) ]]; do
    ((SECONDS - t0 > TIMEOUT)) && die "job $1 not finished after $TIMEOUT s"
    sleep 1
  done
  scontrol -o show job "$1" | grep -o 'JobState=[A-Z_]* .*ExitCode=[0-9:]*' | sed 's/ .* / /'
}
rerun=$(sbatch --parsable --array=2 --cpus-per-task=1 --export="ALL,MORPHGEN=$BIN,MORPHGEN_SHARDS=$TASKS" \
  --output="$run/logs/rerun-%A_%a.out" "$here/generate_array.sbatch" "$campaign" "$run")
rerun=${rerun%%;*}
jobs_submitted+=("$rerun")
st=$(wait_job "$rerun")
[[ $st == "JobState=COMPLETED ExitCode=0:0" ]] || die "rerun of task 2 (job $rerun): $st"
grep -q "0 computed in 0 shards, 2 shards reused" "$run/logs/rerun-${rerun}_2.out" ||
  die "rerun of task 2 recomputed: $(cat "$run/logs/rerun-${rerun}_2.out")"
[[ $(cd "$run/shard-2" && sha256sum shards/*.parquet manifest.json) == "$sums_before" ]] ||
  die "rerunning task 2 changed its shard files or manifest"
echo "  rerun of task 2 (job $rerun): $(tail -n 1 "$run/logs/rerun-${rerun}_2.out")"
guess=$(sbatch --parsable --array=2 --cpus-per-task=1 --export="ALL,MORPHGEN=$BIN" \
  --output="$run/logs/guess-%A_%a.out" "$here/generate_array.sbatch" "$campaign" "$run")
guess=${guess%%;*}
jobs_submitted+=("$guess")
st=$(wait_job "$guess")
[[ $st == "JobState=FAILED ExitCode=2:0" ]] || die "a lone --array=2 without MORPHGEN_SHARDS should exit 2: $st"
grep -q "MORPHGEN_SHARDS" "$run/logs/guess-${guess}_2.out" || die "no hint in $(cat "$run/logs/guess-${guess}_2.out")"
echo "  lone --array=2 without MORPHGEN_SHARDS: refused ($(cat "$run/logs/guess-${guess}_2.out"))"

# ---- the merged dataset --------------------------------------------------------------
"$BIN" validate "$run/dataset" || die "morphgen validate $run/dataset failed"
"$BIN" generate "$campaign" --out "$WORK/single" --quiet --threads "$cores" >/dev/null ||
  die "single-process generate failed"
"$py" - "$run/dataset" "$WORK/single" <<'PY' || die "merged dataset differs from the single-process run"
import glob, json, os, sys
import pyarrow.parquet as pq
import pyarrow as pa

def table(d):
    files = sorted(glob.glob(os.path.join(d, "shards", "*.parquet")))
    t = pa.concat_tables([pq.read_table(f) for f in files]).drop_columns(["wall_time_s"])
    return t.sort_by("index"), len(files)

merged, single = sys.argv[1], sys.argv[2]
(a, na), (b, nb) = table(merged), table(single)
assert (na, nb) == (10, 10), f"shard files: merged {na}, single {nb}"
assert a.num_rows == 40, f"merged rows: {a.num_rows}"
assert a.schema.equals(b.schema, check_metadata=True), "schemas differ"
for name in a.column_names:
    assert a.column(name).equals(b.column(name)), f"column {name} differs"
assert a.column("index").to_pylist() == list(range(40))
for f in ("README.md", "campaign.toml"):
    assert open(os.path.join(merged, f), "rb").read() == open(os.path.join(single, f), "rb").read(), f"{f} differs"
sa, sb = (json.load(open(os.path.join(d, "stats.json"))) for d in (merged, single))
for s in (sa, sb):
    s["columns"].pop("wall_time_s")
assert sa == sb, "stats.json differs (wall_time_s aside)"
ma, mb = (json.load(open(os.path.join(d, "manifest.json"))) for d in (merged, single))
for m in (ma, mb):
    # Checksums cover wall times; provenance names the host, threads and times of each
    # writer; the summaries' checksums cover stats.json, which holds wall times.
    m.pop("summaries_sha256", None)
    for s in m["shards"]:
        s.pop("sha256")
        s.pop("provenance", None)
assert ma == mb, "manifest.json differs (checksums and provenance aside)"
print(f"merged == single-process run: {a.num_rows} rows, {a.num_columns} columns (wall_time_s aside), "
      "card, stats and manifest")
PY
ok=1
say "PASS: $TASKS-task array on $cores CPUs + merge in ${t_jobs} s; total $((SECONDS - t_start)) s"
