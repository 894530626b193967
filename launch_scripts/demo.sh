#!/usr/bin/env bash
# The feed axis demo, from a fresh clone: the paper's experiment on three real ROS 2 nodes over DDS.
#
#   launch_scripts/demo.sh [--domain N] [--pp-seconds S] [--mrac-seconds S]
#   launch_scripts/demo.sh --drill [--domain N]
#
# --drill: the drilling cycle instead of the sine (steps 3 and 5 differ): the plant gets a
#    workpiece (params/drill.yaml: surface at 20 mm, 1.5 V of thrust), the controller the
#    precision configuration; `feedctl drill` sends a blind-hole goal (10 mm deep at 2 mm/s, 0.2 s
#    dwell) on feed/drill_cycle and prints progress lines from the action's feedback and its
#    result, then the workpiece is made 5 mm thin (`feedctl param set`) and a through-hole goal
#    (8 mm at 2 mm/s: the drill breaks through at 25 mm) runs; the bag is bags/drill_<timestamp>.
#
# 1. cargo build --release (the whole workspace, into target/);
# 2. on ROS_DOMAIN_ID = N (default 42; also FEED_DEMO_DOMAIN_ID=N) starts feed_recorder (bag
#    bags/demo_<timestamp>; first, so the bag holds the run from its first sample), then
#    feed_plant_sim (realtime, 1 kHz, paper.yaml: the identified plant with friction) and
#    feed_controller (pole placement); as root, the plant, controller and recorder run under
#    SCHED_FIFO 60, 50 and 40 (the plant busy-waits 0.1 ms before each deadline);
# 3. waits until the controller answers on its parameter service and publishes its state, sends the
#    paper's reference (2 Hz sine, 50 mm amplitude), runs pole placement for 10 s, switches to MRAC
#    through the parameter service (`feedctl param set /feed_controller controller mrac`), runs
#    20 s more, printing phase, elapsed time and tracking error once per second;
# 4. stops recorder, controller and plant with SIGINT (in that order, so the bag holds no
#    shutdown transient) and waits for each to exit;
# 5. runs feed_report on the bag: metrics of each controller phase, plot bags/demo_<timestamp>.png.
# Node logs go to bags/demo_<timestamp>.logs/; on any failure the script says what failed and
# prints the tail of each log. Needs no ROS installation and no Python. Builds into target/ (or
# wherever CARGO_TARGET_DIR points cargo). Takes ≈ 35 s after the build with the default phases.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
cd "$root"

domain=${FEED_DEMO_DOMAIN_ID:-42}
pp_s=10
mrac_s=20
drill=false
usage="usage: $0 [--domain N] [--pp-seconds S] [--mrac-seconds S] | $0 --drill [--domain N]"
while [ $# -gt 0 ]; do
    case "$1" in
        --drill) drill=true; shift ;;
        --domain) domain=${2:?$usage}; shift 2 ;;
        --pp-seconds) pp_s=${2:?$usage}; shift 2 ;;
        --mrac-seconds) mrac_s=${2:?$usage}; shift 2 ;;
        -h|--help) echo "$usage"; exit 0 ;;
        *) echo "demo: unknown argument '$1'" >&2; echo "$usage" >&2; exit 2 ;;
    esac
done
if ! [[ "$domain" =~ ^[0-9]+$ ]] || ! { [ "$domain" -le 101 ] || { [ "$domain" -ge 215 ] && [ "$domain" -le 232 ]; }; }; then
    echo "demo: ROS domain '$domain' is not valid (0-101 or 215-232)" >&2
    exit 2
fi
for v in "$pp_s" "$mrac_s"; do
    [[ "$v" =~ ^[0-9]+$ ]] && [ "$v" -ge 1 ] || { echo "demo: phase lengths are whole seconds >= 1, got '$v'" >&2; exit 2; }
done
export ROS_DOMAIN_ID=$domain

params="$here/params/paper.yaml"
demo=demo
controller_params=(--params-file "$params")
plant_params=(--params-file "$params")
if $drill; then
    demo=drill
    controller_params+=(--params-file "$here/params/precision.yaml" --params-file "$here/params/drill.yaml")
    plant_params+=(--params-file "$here/params/drill.yaml")
fi
# As root (a cell PC's real-time setup) the loop runs SCHED_FIFO, the recorder below it so that the
# bag stays whole; elsewhere the nodes warn and run on. Under the normal scheduler of a 2-core
# machine the plant missed 5.4 % of its periods, MRAC (answers several periods late) hit ±10 V,
# and in a drill cut at 20 µm a missed period is a 1 ms hold of the command in the material.
recorder_params=()
if [ "$(id -u)" -eq 0 ]; then
    controller_params+=(-p thread_priority:=50)
    plant_params+=(-p thread_priority:=60 -p spin_s:=0.0001)
    recorder_params+=(-p thread_priority:=40)
fi
# cargo's output: target/release, or wherever CARGO_TARGET_DIR points cargo (relative to the repo).
target_dir=${CARGO_TARGET_DIR:-target}
case "$target_dir" in /*) ;; *) target_dir="$root/$target_dir" ;; esac
bin="$target_dir/release"
ts=$(date +%Y%m%d_%H%M%S)
bag="$root/bags/${demo}_$ts"
logs="$root/bags/${demo}_$ts.logs"
png="$root/bags/${demo}_$ts.png"
report_json="$root/bags/${demo}_$ts.report.json"

t0=$EPOCHREALTIME
elapsed() { awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }
say() { printf '[demo %6ss] %s\n' "$(elapsed)" "$*"; }

# ---------------------------------------------------------------- processes and cleanup
declare -A pids=()
names=()    # start order
failed=""

tail_logs() {
    [ -d "$logs" ] || return 0
    for f in "$logs"/*.log; do
        [ -e "$f" ] || continue
        echo "----- last lines of $f -----" >&2
        tail -n 25 "$f" >&2 || true
    done
}

# stop NAME: SIGINT, then wait up to 10 s for the exit (SIGKILL after that, reported as a failure).
stop() {
    local name=$1 pid=${pids[$1]:-} rc=0
    [ -n "$pid" ] || return 0
    unset "pids[$name]"
    if kill -0 "$pid" 2>/dev/null; then
        kill -INT "$pid" 2>/dev/null || true
        # Wait for the exit, bounded (`wait` has no timeout); tail polls the pid every 0.1 s.
        timeout 10 tail --pid="$pid" -s 0.1 -f /dev/null 2>/dev/null || true
        if kill -0 "$pid" 2>/dev/null; then
            echo "demo: $name (pid $pid) did not exit within 10 s of SIGINT; killing it" >&2
            kill -KILL "$pid" 2>/dev/null || true
            wait "$pid" 2>/dev/null || true
            return 1
        fi
    fi
    wait "$pid" 2>/dev/null || rc=$?
    return "$rc"
}

cleanup() {
    local status=$?
    trap - EXIT INT TERM
    local i
    for (( i=${#names[@]}-1; i>=0; i-- )); do
        stop "${names[$i]}" || true
    done
    if [ "$status" -ne 0 ]; then
        echo >&2
        echo "demo: FAILED${failed:+: $failed} (exit $status)" >&2
        tail_logs
        [ -d "$logs" ] && echo "demo: full logs in $logs" >&2
    fi
    exit "$status"
}
trap cleanup EXIT
trap 'failed="interrupted"; exit 130' INT TERM

die() { failed="$*"; exit 1; }

start() {
    local name=$1; shift
    "$bin/$name" "$@" >"$logs/$name.log" 2>&1 &
    pids[$name]=$!
    names+=("$name")
    say "started $name (pid ${pids[$name]}), log $logs/$name.log"
}

alive() {
    local n
    for n in "${names[@]}"; do
        if [ -n "${pids[$n]:-}" ] && ! kill -0 "${pids[$n]}" 2>/dev/null; then
            local rc=0
            wait "${pids[$n]}" || rc=$?
            unset "pids[$n]"
            die "$n exited unexpectedly (exit code $rc)"
        fi
    done
}

# wait_for WHAT TIMEOUT_S COMMAND...: runs COMMAND until it succeeds (each try bounded by its own
# timeout), checking that the nodes are alive, for at most TIMEOUT_S seconds.
wait_for() {
    local what=$1 limit=$2; shift 2
    local deadline=$(( $(date +%s) + limit ))
    until "$@" >/dev/null 2>&1; do
        alive
        [ "$(date +%s)" -lt "$deadline" ] || die "timed out after ${limit} s waiting for $what"
        sleep 0.1   # poll interval of a condition wait
    done
    say "$what: ok"
}

# The number after "key": in a one-line JSON object (null when absent or NaN).
json_num() { sed -n "s/.*\"$1\": *\(-\{0,1\}[0-9][0-9.eE+-]*\|null\).*/\1/p" | head -n 1; }
json_str() { sed -n "s/.*\"$1\": *\"\([^\"]*\)\".*/\1/p" | head -n 1; }

# ---------------------------------------------------------------- build
say "building the workspace: cargo build --release (first build takes a few minutes)"
build_t0=$(date +%s)
cargo build --release --workspace || die "cargo build --release failed"
build_s=$(( $(date +%s) - build_t0 ))
say "build done in ${build_s} s"
t0=$EPOCHREALTIME    # timings below are after the build
for exe in feed_plant_sim feed_controller feed_recorder feed_report feedctl; do
    [ -x "$bin/$exe" ] || die "$bin/$exe was not built"
done
feedctl="$bin/feedctl"

mkdir -p "$logs"
say "ROS_DOMAIN_ID=$ROS_DOMAIN_ID; bag $bag; logs $logs"

# Nobody else may be on this domain (a second controller would answer our parameter calls).
if "$feedctl" --timeout 1 param get /feed_controller controller >/dev/null 2>&1; then
    die "a feed_controller already answers on ROS_DOMAIN_ID=$ROS_DOMAIN_ID: stop it or pick another domain (--domain N)"
fi

# ---------------------------------------------------------------- start the nodes
# The recorder first: its readers exist before the first controller_state is published, so the
# bag starts with the run instead of with what DDS re-sends to a reader that joined late.
start feed_recorder --ros-args -p output:="$bag" "${recorder_params[@]}"
wait_for "feed_recorder recording" 30 grep -q '^recording ' "$logs/feed_recorder.log"
start feed_plant_sim --ros-args "${plant_params[@]}" -p mode:=realtime -p rate_hz:=1000.0 \
    -p stats_file:="$logs/feed_plant_sim.stats.json"
start feed_controller --ros-args "${controller_params[@]}" -p controller:=pole_placement

wait_for "feed_controller parameter service" 30 "$feedctl" --timeout 2 param get /feed_controller controller
wait_for "feed/controller_state flowing" 30 "$feedctl" --timeout 2 echo state --count 1 --json

# ---------------------------------------------------------------- the experiment
# progress PHASE SECONDS: once per second, phase, elapsed time and the latest tracking error.
progress() {
    local phase=$1 seconds=$2
    local phase_t0=$EPOCHREALTIME
    local end
    end=$(awk -v a="$phase_t0" -v s="$seconds" 'BEGIN { printf "%.6f", a + s }')
    while :; do
        alive
        local now remaining
        now=$EPOCHREALTIME
        remaining=$(awk -v e="$end" -v n="$now" 'BEGIN { r = e - n; printf "%.3f", (r > 0 ? r : 0) }')
        [ "$remaining" != "0.000" ] || break
        local line err ctl t
        line=$("$feedctl" --timeout 1 echo state --count 1 --json 2>/dev/null || true)
        t=$(awk -v a="$phase_t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%5.1f", b - a }')
        if [ -n "$line" ]; then
            err=$(printf '%s\n' "$line" | json_num tracking_error)
            ctl=$(printf '%s\n' "$line" | json_str controller)
            err=$(awk -v e="${err:-null}" 'BEGIN { if (e == "null") print "n/a"; else printf "%+8.3f mm", e * 1000 }')
            say "phase $phase  t=${t} s / ${seconds} s  controller $ctl  tracking error $err"
        else
            say "phase $phase  t=${t} s / ${seconds} s  (no controller_state within 1 s)"
        fi
        # Sleep to the next whole second of the phase (or its end): a pacing, not a synchronisation.
        local pause
        pause=$(awk -v a="$phase_t0" -v e="$end" -v n="$EPOCHREALTIME" \
            'BEGIN { t = a + int(n - a) + 1; if (t > e) t = e; p = t - n; printf "%.3f", (p > 0 ? p : 0) }')
        sleep "$pause"
    done
}

# cycle NAME GOAL: one drill cycle through feedctl, its progress lines prefixed, its result kept.
cycle() {
    local name=$1 goal=$2
    say "$name: feedctl drill \"$goal\""
    "$feedctl" --timeout 30 drill "$goal" --every 0.5 > >(while IFS= read -r l; do say "  $name | $l"; done) \
        || die "the $name cycle did not succeed (feedctl drill exit $?)"
    alive
}

if $drill; then
    cycle "blind hole" "{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}"
    say "a 5 mm plate for the through hole: feedctl param set /feed_plant_sim workpiece.thickness_m 0.005"
    "$feedctl" --timeout 5 param set /feed_plant_sim workpiece.thickness_m 0.005 || die "feedctl param set workpiece.thickness_m failed"
    cycle "through hole" "{surface_position: 0.02, depth: 0.008, feed_rate: 0.002, dwell_time: 0.1, retract_position: 0.0}"
else
say "reference: feedctl reference sine --amplitude 0.05 --frequency 2"
"$feedctl" --timeout 5 reference sine --amplitude 0.05 --frequency 2 || die "feedctl reference failed"
say "phase 1: pole placement for ${pp_s} s"
progress pole_placement "$pp_s"

say "switching: feedctl param set /feed_controller controller mrac"
"$feedctl" --timeout 5 param set /feed_controller controller mrac || die "feedctl param set controller mrac failed"
active=$("$feedctl" --timeout 5 param get /feed_controller controller 2>/dev/null || true)
case "$active" in
    *mrac*) ;;
    *) die "after the switch feed_controller reports controller='$active', not mrac" ;;
esac
structure=$("$feedctl" --timeout 5 param get /feed_controller mrac.structure 2>/dev/null || echo '?')
say "phase 2: MRAC (mrac.structure ${structure##*: }) for ${mrac_s} s"
progress mrac "$mrac_s"
fi

# ---------------------------------------------------------------- stop, in order
say "stopping (SIGINT): feed_recorder, feed_controller, feed_plant_sim (the recorder first: no shutdown transient in the bag)"
stop feed_recorder || die "feed_recorder did not stop cleanly"
stop feed_controller || die "feed_controller did not stop cleanly"
stop feed_plant_sim || die "feed_plant_sim did not stop cleanly"
names=()
[ -f "$bag/metadata.yaml" ] || die "the bag $bag has no metadata.yaml"
say "all nodes stopped; recorder: $(grep -m1 '^saved ' "$logs/feed_recorder.log" || echo 'no saved line')"

# ---------------------------------------------------------------- report
say "feed_report $bag --plot $png"
"$bin/feed_report" "$bag" --plot "$png" --json "$report_json" >/dev/null 2>"$logs/feed_report.log" \
    || { cat "$logs/feed_report.log" >&2; die "feed_report failed"; }
run_s=$(elapsed)

echo
echo "================ metrics of the run (feed_report) ================"
cat "$logs/feed_report.log"
echo "=================================================================="
[ -s "$png" ] || die "feed_report wrote no plot"
if [ -s "$logs/feed_plant_sim.stats.json" ]; then
    echo "plant loop statistics: $logs/feed_plant_sim.stats.json"
fi
echo "bag:     $bag"
echo "plot:    $png"
echo "metrics: $report_json"
echo "logs:    $logs"
echo "timing:  build ${build_s} s, run ${run_s} s after the build"
