#!/usr/bin/env bash
# Every test of the project, from a fresh clone: one shared release build, the Rust unit and
# integration tests (including the ones that start the real nodes over DDS), then the Python tests
# against real rclpy (ROS 2 Kilted from PyPI) and the independent bag readers.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
export CARGO_TERM_COLOR=never
start=$(date +%s)
step() { printf '\n=== %s (%ds) ===\n' "$*" $(( $(date +%s) - start )); }

step "cargo build (release, whole workspace)"
cargo build --release --workspace --all-targets
export FEED_BIN_DIR="$root/target/release"

step "Rust tests"
set +e
cargo test --release --workspace --no-fail-fast 2>&1 | tee tests/.rust-tests.log
rust_status=${PIPESTATUS[0]}
set -e

step "vendored RustDDS's own unit tests (the in-tree patches' tests among them, third_party/README.md)"
set +e
CARGO_TARGET_DIR="$root/target" cargo test --release --manifest-path third_party/rustdds/Cargo.toml --lib 2>&1 | tee tests/.vendored-tests.log
vendored_status=${PIPESTATUS[0]}
set -e

step "fault campaign (quick: loss, delay, jitter, link-down between two network namespaces)"
set +e
bash tests/faults.sh --quick --check 2>&1 | tee tests/.faults.log
faults_status=${PIPESTATUS[0]}
set -e

step "Python environment (rclpy, feed_msgs interface build, bag readers)"
bash tests/setup_python.sh
# shellcheck disable=SC1091
source build/env.sh

step "Python tests (real rclpy peer, bag readers)"
set +e
"$root/.venv/bin/python" -m pytest -q tests/rclpy tests/bag tests/launch 2>&1 | tee tests/.py-tests.log
py_status=${PIPESTATUS[0]}
set -e

step "done"
read -r rust_passed rust_failed < <(grep -hE '^test result:' tests/.rust-tests.log tests/.vendored-tests.log | awk '{p+=$4; f+=$6} END {print p+0, f+0}')
py_line=$(grep -E '[0-9]+ (passed|failed)' tests/.py-tests.log | tail -n 1)
py_passed=$(sed -nE 's/(^|.*[^0-9])([0-9]+) passed.*/\2/p' <<<"$py_line"); py_passed=${py_passed:-0}
py_failed=$(sed -nE 's/(^|.*[^0-9])([0-9]+) failed.*/\2/p' <<<"$py_line"); py_failed=${py_failed:-0}
echo "rust: $rust_passed passed, $rust_failed failed; python: $py_passed passed, $py_failed failed"
[ "$rust_status" -eq 0 ] || echo "Rust tests failed (see tests/.rust-tests.log)"
[ "$vendored_status" -eq 0 ] || echo "vendored RustDDS tests failed (see tests/.vendored-tests.log)"
[ "$py_status" -eq 0 ] || echo "Python tests failed (see tests/.py-tests.log)"
[ "$faults_status" -eq 0 ] || echo "fault campaign failed (see tests/.faults.log)"
echo "total: $((rust_passed + py_passed)) passed, $((rust_failed + py_failed)) failed"
[ "$rust_status" -eq 0 ] && [ "$vendored_status" -eq 0 ] && [ "$py_status" -eq 0 ] && [ "$faults_status" -eq 0 ]
