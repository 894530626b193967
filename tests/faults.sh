#!/usr/bin/env bash
# The network fault campaign: feed_plant_sim (real time, 1 kHz) in one network namespace,
# feed_controller (pole placement, the paper's 2 Hz sine) and feed_recorder in another, joined by
#   - a user-space relay between two TUN devices (tests/faults/netrelay.py: loss, delay, jitter
#     and the reordering jitter brings, both directions, multicast too; deterministic per seed),
#   - or a veth pair (link-down: the plant side's end is taken down for LINK_DOWN_S).
# Each case records the controller's states and judges the run with feed_report (peak tracking
# error over the last WINDOW_S, time at the command limit). Prints the table for the README.
#
#   tests/faults.sh [--seconds S] [--quick] [--check] [--cases "base loss1 loss5 loss10 delay2 jitter2 linkdown"]
#                   [--params-file FILE]...   (overlays on paper.yaml, for every node, e.g. precision.yaml)
#
# --check (tests/run.sh): fail unless every case ran to its end with the loop closed throughout:
# the plant stepped every cycle, the controller's states cover the run (also after the link came
# back), the relay dropped about the asked fraction, and under loss the drive applied planned
# commands. The tracking figures are printed, not asserted: on a shared 2-core machine a
# descheduled moment moves a peak more than a fault does.
#
# Root is needed (namespaces, TUN); every case is bounded in time, runs on a private domain in
# private namespaces, and the namespaces and the relay are removed on exit, also on failure.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
bin=${FEED_BIN_DIR:-$root/target/release}
seconds=8
check=""
cases="base loss1 loss5 loss10 delay2 jitter2 linkdown"
params=(--ros-args --params-file "$root/launch_scripts/params/paper.yaml")
while [ $# -gt 0 ]; do
    case "$1" in
        --seconds) seconds=$2; shift 2 ;;
        --quick) seconds=5; shift ;;
        --check) check=1; shift ;;
        --cases) cases=$2; shift 2 ;;
        --params-file) params+=(--params-file "$(realpath "$2")"); shift 2 ;;
        *) echo "usage: $0 [--seconds S] [--quick] [--check] [--cases LIST] [--params-file FILE]..." >&2; exit 2 ;;
    esac
done
for exe in feed_plant_sim feed_controller feed_recorder feed_report; do
    [ -x "$bin/$exe" ] || { echo "faults.sh: $bin/$exe missing (cargo build --release first)" >&2; exit 2; }
done
work=$(mktemp -d /tmp/feed_faults.XXXXXX)
tag="ff$$"
ns_a="${tag}_plant"
ns_b="${tag}_ctl"
relay_pid=""
domain=${FAULTS_DOMAIN:-44}
window_s=2
link_down_s=1.25

cleanup() {
    set +e
    [ -n "$relay_pid" ] && kill "$relay_pid" 2>/dev/null && wait "$relay_pid" 2>/dev/null
    relay_pid=""
    for ns in "$ns_a" "$ns_b"; do
        if ip netns pids "$ns" >/dev/null 2>&1; then
            for p in $(ip netns pids "$ns"); do kill -9 "$p" 2>/dev/null; done
            ip netns del "$ns" 2>/dev/null
        fi
    done
}
trap 'cleanup; [ -n "${FAULTS_KEEP:-}" ] || rm -rf "$work"' EXIT

ns_up() {
    for ns in "$ns_a" "$ns_b"; do
        ip netns add "$ns"
        ip netns exec "$ns" ip link set lo up
    done
}

# addresses 10.77.0.1 (plant side) and 10.77.0.2 (controller side), multicast routed over the link
link_config() { # ns dev addr
    ip link set "$2" netns "$1"
    ip netns exec "$1" ip addr add "$3/24" dev "$2"
    ip netns exec "$1" ip link set "$2" multicast on
    ip netns exec "$1" ip link set "$2" up
    ip netns exec "$1" ip route add 224.0.0.0/4 dev "$2"
}

relay_up() { # relay args...
    ns_up
    python3 "$root/tests/faults/netrelay.py" --tun-a "${tag}a" --tun-b "${tag}b" --ready "$work/relay.ready" \
        --stats "$work/relay.json" "$@" &
    relay_pid=$!
    for _ in $(seq 100); do [ -e "$work/relay.ready" ] && break; sleep 0.05; done
    [ -e "$work/relay.ready" ] || { echo "faults.sh: the relay did not start" >&2; exit 1; }
    rm -f "$work/relay.ready"
    link_config "$ns_a" "${tag}a" 10.77.0.1
    link_config "$ns_b" "${tag}b" 10.77.0.2
}

veth_up() {
    ns_up
    ip link add "${tag}a" type veth peer name "${tag}b"
    link_config "$ns_a" "${tag}a" 10.77.0.1
    link_config "$ns_b" "${tag}b" 10.77.0.2
}

sine=(-p reference.waveform:=sine -p reference.amplitude:=0.05 -p reference.frequency:=2.0)

# one run: controller + recorder on the controller side, the plant for $seconds on the plant side
run_loop() { # case-name [during-run hook]
    local name=$1 hook=${2:-} dir="$work/$1"
    mkdir -p "$dir"
    export ROS_DOMAIN_ID=$domain
    ip netns exec "$ns_b" "$bin/feed_recorder" "${params[@]}" -p output:="$dir/bag" \
        -p topics:=feed/controller_state,feed/command,feed/joint_states >"$dir/recorder.out" 2>"$dir/recorder.err" &
    local rec=$!
    ip netns exec "$ns_b" "$bin/feed_controller" "${params[@]}" "${sine[@]}" >"$dir/controller.out" 2>"$dir/controller.err" &
    local ctl=$!
    ip netns exec "$ns_a" "$bin/feed_plant_sim" "${params[@]}" -p mode:=realtime -p duration_s:="$seconds" \
        -p stats_file:="$dir/plant.json" >"$dir/plant.out" 2>"$dir/plant.err" &
    local plant=$!
    [ -n "$hook" ] && $hook
    local limit=$(( ${seconds%.*} + 90 ))
    # The plant writes its stats when its last period is done: stop the controller at once, or
    # its measurement timeout (0.1 s) fires on the plant's end while the plant tears down DDS,
    # and the timed-out states (0 V, the reference moving on) enter the last-2-s figures.
    for _ in $(seq $((limit * 100))); do [ -e "$dir/plant.json" ] && break; kill -0 "$plant" 2>/dev/null || break; sleep 0.01; done
    kill -INT "$ctl" 2>/dev/null || true
    for _ in $(seq 200); do kill -0 "$plant" 2>/dev/null || break; sleep 0.01; done
    kill -9 "$plant" 2>/dev/null || true
    wait "$plant" 2>/dev/null || true
    kill -INT "$ctl" "$rec" 2>/dev/null || true
    for _ in $(seq 200); do kill -0 "$ctl" 2>/dev/null || kill -0 "$rec" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$ctl" "$rec" 2>/dev/null || true
    wait "$ctl" "$rec" 2>/dev/null || true
    "$bin/feed_report" --window "$window_s" --json "$dir/report.json" "$dir/bag" >/dev/null 2>"$dir/report.err" || true
}

link_down_hook() {
    sleep $(( seconds / 2 ))
    ip netns exec "$ns_a" ip link set "${tag}a" down
    sleep "$link_down_s"
    ip netns exec "$ns_a" ip link set "${tag}a" up
    ip netns exec "$ns_a" ip route add 224.0.0.0/4 dev "${tag}a" 2>/dev/null || true
}

row() { # case-name label expected-loss
    python3 - "$work/$1" "$2" "$3" "$seconds" "$check" "$work/failures" <<'EOF'
import json, sys, os
d, label, loss, seconds, check, failures = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), sys.argv[5], sys.argv[6]
def load(p):
    try:
        return json.load(open(os.path.join(d, p)))
    except Exception:
        return None
r, p = load("report.json") or {}, load("plant.json") or {}
x = load("../relay.json") or {}
def mm(v):
    return "n/a" if v is None else f"{v * 1e3:.2f} mm"
te = r.get("tracking_error_m") or {}
whole = max((s["tracking_error_m"]["peak"] for s in r.get("segments", [])), default=None)
cmd = r.get("command_v") or {}
sat, peak = cmd.get("saturated_time_s"), cmd.get("peak")
peak = "n/a" if peak is None else f"{peak:.2f} V"
sat = "n/a" if sat is None else f"{sat * 1e3:.0f} ms"
print(f"| {label} | {mm(te.get('peak_last_2s'))} | {mm(whole)} | {peak} | {sat} | "
      f"{p.get('missed_cycles', 'n/a')} | {p.get('planned_cycles', 'n/a')} | {x.get('dropped', '-')} | {x.get('reordered', '-')} |")
if check:
    bad = []
    if p.get("cycles") != round(seconds * 1000):
        bad.append(f"the plant stepped {p.get('cycles')} of {round(seconds * 1000)} cycles")
    closed_s = seconds - (1.25 if "link down" in label else 0.0)  # no states while the link is down
    # The states start once discovery is through, which under loss can take a second or more
    # (a fresh-clone run at 10 %: the states spanned 4.0 of 5 s); from then on every answered
    # sample has its state, so the count follows the span and the loss (lost samples are not
    # answered; nor are those that come after a newer one, 12-13 % under 2 +- 1 ms of jitter), and
    # the span must reach the end of the run. A loop that broke off for a second fails both.
    span_s = r.get("end_s", 0)
    if r.get("samples", 0) < 0.7 * (1.0 - loss) * min(span_s, closed_s) * 1000 or span_s < seconds - 1.5:
        bad.append(f"controller states: {r.get('samples')} samples to {r.get('end_s')} s (the loop did not stay closed)")
    sent = x.get("a_to_b", 0) + x.get("b_to_a", 0)
    if loss > 0 and not (0.5 * loss <= x.get("dropped", 0) / max(sent, 1) <= 1.5 * loss):
        bad.append(f"the relay dropped {x.get('dropped')} of {sent} packets, asked {loss}")
    # Lost samples and commands leave periods without an answer: the drive applies the plan the
    # last command carried over DDS for them.
    if loss > 0 and not p.get("planned_cycles", 0) > 0:
        bad.append(f"the plant applied no planned command in {p.get('missed_cycles')} missed cycles")
    if bad:
        with open(failures, "a") as f:
            f.write(f"{label}: " + "; ".join(bad) + "\n")
EOF
}

echo "| case | peak tracking error, last ${window_s} s | peak tracking error, whole run | peak command | saturated | plant missed cycles | of them on the plan | packets dropped | packets reordered |"
echo "|---|---|---|---|---|---|---|---|---|"
# The link-down case runs 8 s at least, so its last-2-s window starts after the loop is back
# (in 5 s the link came up at 3.25 s, and the window, from 3 s, measured the outage again).
run_seconds=$seconds
for c in $cases; do
    loss=0
    seconds=$run_seconds
    if [ "$c" = linkdown ] && [ "${seconds%.*}" -lt 8 ]; then seconds=8; fi
    rm -f "$work/relay.json"
    case "$c" in
        base) relay_up; run_loop "$c"; label="relay, no fault" ;;
        loss1) relay_up --loss 0.01 --seed 1; run_loop "$c"; label="1 % loss"; loss=0.01 ;;
        loss5) relay_up --loss 0.05 --seed 1; run_loop "$c"; label="5 % loss"; loss=0.05 ;;
        loss10) relay_up --loss 0.10 --seed 1; run_loop "$c"; label="10 % loss"; loss=0.10 ;;
        delay2) relay_up --delay-ms 2 --seed 1; run_loop "$c"; label="2 ms fixed delay" ;;
        jitter2) relay_up --delay-ms 2 --jitter-ms 1 --seed 1; run_loop "$c"; label="2 ± 1 ms delay" ;;
        linkdown) veth_up; run_loop "$c" link_down_hook; label="link down ${link_down_s} s (veth)" ;;
        *) echo "faults.sh: unknown case $c" >&2; exit 2 ;;
    esac
    cleanup
    row "$c" "$label" "$loss"
done
if [ -s "$work/failures" ]; then
    echo "faults.sh: checks failed:" >&2
    cat "$work/failures" >&2
    exit 1
fi
