#!/usr/bin/env bash
# Every benchmark of the project, by hand (not part of tests/run.sh): one release build, then
#  a) dds_lockstep: lockstep closed loop over DDS, feed_controller and an rclpy echo in its place
#     (steps/s, sample->command round trip median/p99/max from the plant's stats_file), default and
#     one-CPU setups;
#  b) dds_realtime: real time 1 kHz for 60 s per row (missed cycles, period jitter), default and
#     one-CPU setups (in the host network namespace and in one of their own) and the machine's floor;
#  c) feed_sim_wall: feed_sim 20 s with friction, executable and library wall time;
#  e) bench_drill.sh: the DrillCycle action's goal -> accepted and goal -> first motion over DDS;
#  and the per-step benches of the crates (feed_controller, feed_plant_sim, feed_bag, feed_sim:
#  a drill cycle offline).
# Prints a summary table at the end; the full output is in tests/.bench.log.
#
# Usage: tests/bench.sh [--quick]   (--quick: 2 s lockstep, 10 s real time, 2 feed_sim runs)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
export CARGO_TERM_COLOR=never
log="$root/tests/.bench.log"
: > "$log"

lockstep_s=10; realtime_s=60; sim_runs=5
if [[ "${1:-}" == "--quick" ]]; then lockstep_s=2; realtime_s=10; sim_runs=2; fi

step() { printf '\n=== %s ===\n' "$*" | tee -a "$log"; }

step "cargo build --release --workspace --all-targets"
cargo build --release --workspace --all-targets 2>&1 | tail -3
export FEED_BIN_DIR="${FEED_BIN_DIR:-${CARGO_TARGET_DIR:-$root/target}/release}"

if [[ ! -f build/env.sh ]]; then
  step "Python environment (for the rclpy echo)"
  bash tests/setup_python.sh
fi

run() { # name, command...
  local name=$1; shift
  step "$name"
  local status=0
  "$@" 2>&1 | grep -v -E '^\s*(Compiling|Finished|Running|Blocking|Executable)' | tee -a "$log" || status=$?
  [[ $status -eq 0 ]] || echo "!!! $name failed (exit $status)" | tee -a "$log"
}

run "a) lockstep over DDS" cargo bench -q -p feed_system_tests --bench dds_lockstep -- "$lockstep_s"
run "b) real time 1 kHz" cargo bench -q -p feed_system_tests --bench dds_realtime -- "$realtime_s"
run "c) feed_sim 20 s" cargo bench -q -p feed_system_tests --bench feed_sim_wall -- "$sim_runs"
for crate in feed_controller feed_plant_sim feed_bag feed_sim; do
  run "per-step benches: $crate" cargo bench -q -p "$crate"
done
run "e) drill action over DDS" bash tests/bench_drill.sh "$([[ "${1:-}" == "--quick" ]] && echo 5 || echo 20)"

# ---- summary -------------------------------------------------------------------------------
kv() { # bench key -> value from the BENCH lines
  grep -E "^BENCH $1 " "$log" | tail -1 | tr ' ' '\n' | sed -n "s/^$2=//p"
}
row() { printf '| %-52s | %14s | %-22s |\n' "$1" "${2:-n/a}" "$3"; }
echo
echo "=== summary (full output: tests/.bench.log) ==="
printf '| %-52s | %14s | %-22s |\n' "figure" "value" "target"
printf '|%s|%s|%s|\n' "------------------------------------------------------" "----------------" "------------------------"
row "a) lockstep, one CPU, feed_controller: steps/s" "$(kv dds_lockstep rust_steps_per_s)" ">= 5000"
row "a) lockstep, one CPU, feed_controller: median µs" "$(kv dds_lockstep rust_median_us)" "<= 100"
row "a) lockstep, one CPU, feed_controller: p99 µs" "$(kv dds_lockstep rust_p99_us)" "<= 300"
row "a) lockstep, one CPU, feed_controller: max µs" "$(kv dds_lockstep rust_max_us)" ""
row "a) lockstep, one CPU, rclpy echo: steps/s" "$(kv dds_lockstep py_steps_per_s)" ""
row "a) lockstep, one CPU, rclpy echo: median / p99 µs" "$(kv dds_lockstep py_median_us) / $(kv dds_lockstep py_p99_us)" ""
row "a) lockstep, one CPU, rclpy / feed_controller median" "$(kv dds_lockstep ratio_median)" ""
row "a) lockstep, default, feed_controller: steps/s" "$(kv dds_lockstep default_rust_steps_per_s)" ""
row "a) lockstep, default, feed_controller: median / p99" "$(kv dds_lockstep default_rust_median_us) / $(kv dds_lockstep default_rust_p99_us)" ""
row "a) lockstep, default, rclpy echo: median / p99 µs" "$(kv dds_lockstep default_py_median_us) / $(kv dds_lockstep default_py_p99_us)" ""
row "b) real time ${realtime_s} s, one CPU: missed cycles" "$(kv dds_realtime missed) of $(kv dds_realtime cycles)" "0"
row "b) real time, one CPU: period jitter p99 µs" "$(kv dds_realtime jitter_p99_us)" "<= 100"
row "b) real time, one CPU: round trip p50 / p99 µs" "$(kv dds_realtime latency_p50_us) / $(kv dds_realtime latency_p99_us)" ""
row "b) real time, one CPU, own network namespace: missed / round trip p50 / p99 µs" "$(kv dds_realtime own_network_missed) / $(kv dds_realtime own_network_latency_p50_us) / $(kv dds_realtime own_network_latency_p99_us)" ""
row "b) real time, machine floor: missed / jitter p99 µs" "$(kv dds_realtime floor_missed) / $(kv dds_realtime floor_jitter_p99_us)" ""
row "b) real time, default: missed / jitter p99 µs" "$(kv dds_realtime default_missed) / $(kv dds_realtime default_jitter_p99_us)" ""
row "c) feed_sim 20 s PP, executable median ms" "$(kv feed_sim_wall pole_placement_exe_ms)" ""
row "c) feed_sim 20 s PP, library median ms" "$(kv feed_sim_wall pole_placement_lib_ms)" ""
row "c) feed_sim 20 s MRAC, executable median ms" "$(kv feed_sim_wall mrac_exe_ms)" ""
row "c) feed_sim 20 s MRAC, library median ms" "$(kv feed_sim_wall mrac_lib_ms)" ""
row "d) recorder 1 kHz x 3 topics, one CPU: % of a core" "$(kv recorder_cost one_cpu_pct)" "< 5"
row "d) RustDDS floor (take and drop), one CPU: %" "$(kv recorder_cost one_cpu_floor_pct)" ""
row "d) recorder / RustDDS floor, default: %" "$(kv recorder_cost default_pct) / $(kv recorder_cost default_floor_pct)" ""
row "d) recorder's writer path: msg/s" "$(kv recorder_cost writer_msg_per_s)" ">= 200000"
row "e) drill action: goal -> accepted median / max ms" "$(kv drill_action accepted_median_ms) / $(kv drill_action accepted_max_ms)" ""
row "e) drill action: goal -> first motion median / max ms" "$(kv drill_action first_motion_median_ms) / $(kv drill_action first_motion_max_ms)" ""
echo
echo "per-step benches of the crates:"
grep -E 'ns/step|ns/msg|MB/s|msg/s|µs|CPU' "$log" | grep -v -E '^(BENCH|\|)' | grep -v -E 'targets|round trip|dds_' | sed 's/^/  /' || true
if grep -q '^!!! ' "$log"; then echo; grep '^!!! ' "$log"; exit 1; fi
