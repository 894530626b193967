#!/usr/bin/env bash
# The soak (issue 13): feed_plant_sim (real time, 1 kHz), feed_controller (the paper's 2 Hz sine)
# and feed_recorder for S seconds (default 120) in a private network namespace, while a sampler
# reads each process's resident memory (VmRSS) every second. Prints, per process, the RSS once
# the run has settled (at a quarter of it, at least 30 s in: DDS discovery, histories filling to
# their depth and the allocator's arenas take the first 20-30 s), at its end, the peak, and the growth per minute between
# the two; then the loop's own figures (plant cycles and missed ones, controller states, the
# run's tracking error from the bag). A leak of one allocation per cycle would show as ~60k
# allocations a minute; the figures are printed, not asserted (a benchmark, not a timed test).
#
#   tests/soak.sh [--seconds S]      (root: the private namespace; cargo build --release first)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
bin=${FEED_BIN_DIR:-$root/target/release}
seconds=120
while [ $# -gt 0 ]; do
    case "$1" in
        --seconds) seconds=$2; shift 2 ;;
        *) echo "usage: $0 [--seconds S]" >&2; exit 2 ;;
    esac
done
for exe in feed_plant_sim feed_controller feed_recorder feed_report; do
    [ -x "$bin/$exe" ] || { echo "soak.sh: $bin/$exe missing (cargo build --release first)" >&2; exit 2; }
done
work=$(mktemp -d /tmp/feed_soak.XXXXXX)
ns="soak$$"
cleanup() {
    set +e
    if ip netns pids "$ns" >/dev/null 2>&1; then
        for p in $(ip netns pids "$ns"); do kill -9 "$p" 2>/dev/null; done
        ip netns del "$ns" 2>/dev/null
    fi
    [ -n "${SOAK_KEEP:-}" ] || rm -rf "$work"
}
trap cleanup EXIT
ip netns add "$ns"
ip netns exec "$ns" ip link set lo up
ip netns exec "$ns" ip link set lo multicast on
ip netns exec "$ns" ip route add 224.0.0.0/4 dev lo

export ROS_DOMAIN_ID=${SOAK_DOMAIN:-45}
params=(--ros-args --params-file "$root/launch_scripts/params/paper.yaml")
ip netns exec "$ns" "$bin/feed_recorder" "${params[@]}" -p output:="$work/bag" \
    -p topics:=feed/controller_state,feed/command,feed/joint_states >"$work/recorder.out" 2>"$work/recorder.err" &
rec=$!
ip netns exec "$ns" "$bin/feed_controller" "${params[@]}" -p reference.waveform:=sine -p reference.amplitude:=0.05 \
    -p reference.frequency:=2.0 >"$work/controller.out" 2>"$work/controller.err" &
ctl=$!
ip netns exec "$ns" "$bin/feed_plant_sim" "${params[@]}" -p mode:=realtime -p duration_s:="$seconds" \
    -p stats_file:="$work/plant.json" >"$work/plant.out" 2>"$work/plant.err" &
plant=$!

# one line per second: t, then VmRSS [kB] of plant, controller, recorder
rss() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status" 2>/dev/null || echo 0; }
start=$(date +%s.%N)
tick=0
while kill -0 "$plant" 2>/dev/null && [ ! -e "$work/plant.json" ]; do
    if [ $((tick % 100)) -eq 0 ]; then
        now=$(date +%s.%N)
        echo "$(awk -v a="$now" -v b="$start" 'BEGIN { print a - b }') $(rss "$plant") $(rss "$ctl") $(rss "$rec")" >>"$work/rss.txt"
    fi
    tick=$((tick + 1))
    # 10 ms: the controller is stopped as soon as the plant has finished (as in faults.sh), or
    # its measurement timeout fires on the plant's end and enters the last-2-s figure
    sleep 0.01
done
kill -INT "$ctl" 2>/dev/null || true
wait "$plant" 2>/dev/null || true
kill -INT "$ctl" "$rec" 2>/dev/null || true
for _ in $(seq 100); do kill -0 "$ctl" 2>/dev/null || kill -0 "$rec" 2>/dev/null || break; sleep 0.1; done
kill -9 "$ctl" "$rec" 2>/dev/null || true
wait "$ctl" "$rec" 2>/dev/null || true
"$bin/feed_report" --json "$work/report.json" "$work/bag" >/dev/null 2>"$work/report.err" || true

python3 - "$work" "$seconds" <<'EOF'
import json, os, sys
work, seconds = sys.argv[1], float(sys.argv[2])
rows = [list(map(float, l.split())) for l in open(os.path.join(work, "rss.txt")) if len(l.split()) == 4]
def load(p):
    try:
        return json.load(open(os.path.join(work, p)))
    except Exception:
        return {}
print(f"soak: {seconds:.0f} s, {len(rows)} RSS samples (about one a second)")
print("| process | RSS settled | RSS at the end | peak RSS | growth settled -> end |")
print("|---|---|---|---|---|")
settled = next((r for r in rows if r[0] >= max(0.25 * seconds, min(30.0, 0.5 * seconds))), rows[0] if rows else None)
if settled:
    print(f"settled at {settled[0]:.0f} s")
end = rows[-1] if rows else None
for i, name in enumerate(["feed_plant_sim", "feed_controller", "feed_recorder"], start=1):
    if not rows or settled[i] == 0 or end[i] == 0:
        print(f"| {name} | n/a | n/a | n/a | n/a |")
        continue
    minutes = max(end[0] - settled[0], 1e-9) / 60
    growth = (end[i] - settled[i]) / minutes
    peak = max(r[i] for r in rows)
    print(f"| {name} | {settled[i] / 1024:.1f} MiB | {end[i] / 1024:.1f} MiB | {peak / 1024:.1f} MiB | {growth:+.0f} kB/min |")
p, r = load("plant.json"), load("report.json")
te = (r.get("tracking_error_m") or {})
print(f"plant: {p.get('cycles', 'n/a')} cycles, {p.get('missed_cycles', 'n/a')} missed; controller states recorded: "
      f"{r.get('samples', 'n/a')}; peak tracking error (last 2 s): "
      + (f"{te['peak_last_2s'] * 1e3:.2f} mm" if te.get('peak_last_2s') is not None else "n/a"))
EOF
