#!/usr/bin/env bash
# Benchmark e) of tests/bench.sh: the DrillCycle action's latency over DDS, goal sent -> accepted
# and goal sent -> first motion (the first controller state of the cycle), as `feedctl drill`
# measures them on this machine's clock; feed_plant_sim in real time at 1 kHz with a workpiece
# and feed_controller with drill.yaml, both pinned to CPU 1 under SCHED_FIFO when root (the
# one-CPU setup of benchmark b). N short holes (1 mm at 10 mm/s) one after the other.
# Prints one `BENCH drill_action ...` line (medians and maxima in ms) for bench.sh's summary.
#
#   tests/bench_drill.sh [N]   (default 20; needs target/release built)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
bin=${FEED_BIN_DIR:-${CARGO_TARGET_DIR:-$root/target}/release}
n=${1:-20}
export ROS_DOMAIN_ID=${BENCH_DRILL_DOMAIN:-221}
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
work=$(mktemp -d /tmp/bench_drill.XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT

rt=()
[ "$(id -u)" -eq 0 ] && rt=(-p cpu_affinity:=1 -p thread_priority:=50)
params=(--params-file "$root/launch_scripts/params/paper.yaml" --params-file "$root/launch_scripts/params/drill.yaml")
"$bin/feed_plant_sim" --ros-args "${params[@]}" -p mode:=realtime -p spin_s:=0.0001 "${rt[@]}" > "$work/plant.log" 2>&1 &
pids+=($!)
"$bin/feed_controller" --ros-args "${params[@]}" "${rt[@]}" > "$work/controller.log" 2>&1 &
pids+=($!)
# Ready when the controller answers a parameter request and its states flow (no fixed sleep).
for _ in $(seq 60); do
    "$bin/feedctl" --timeout 1 echo state --count 1 --json > /dev/null 2>&1 && break
done

goal="{surface_position: 0.005, depth: 0.001, feed_rate: 0.01, dwell_time: 0.0, retract_position: 0.0}"
: > "$work/reports.jsonl"
for i in $(seq "$n"); do
    "$bin/feedctl" --timeout 10 drill --json "$goal" 2>> "$work/feedctl.log" | tail -n 1 >> "$work/reports.jsonl" \
        || { echo "bench_drill: cycle $i failed" >&2; tail -5 "$work/controller.log" >&2; exit 1; }
done
python3 - "$work/reports.jsonl" <<'EOF'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
acc = [r["accepted_after_s"] * 1e3 for r in rows]
mot = [r["first_motion_after_s"] * 1e3 for r in rows if r.get("first_motion_after_s") is not None]
ok = sum(r["status"] == "succeeded" for r in rows)
print(f"drill action over DDS, {len(rows)} goals ({ok} succeeded): goal -> accepted median {statistics.median(acc):.2f} ms "
      f"max {max(acc):.2f} ms; goal -> first motion median {statistics.median(mot):.2f} ms max {max(mot):.2f} ms")
print(f"BENCH drill_action goals={len(rows)} succeeded={ok} accepted_median_ms={statistics.median(acc):.2f} "
      f"accepted_max_ms={max(acc):.2f} first_motion_median_ms={statistics.median(mot):.2f} first_motion_max_ms={max(mot):.2f}")
EOF
