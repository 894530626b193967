#!/usr/bin/env bash
# Regenerates launch_scripts/params/warm_start.yaml: runs the MRAC (relative_degree_3, the
# default structure) offline with feed_sim on the paper's design (paper.yaml, friction on) and
# the paper's 2 Hz / 50 mm sine for SECONDS (default 60) of simulated time, records the run as a
# bag, and writes θ and ρ of the last controller_state into the params file.
#
#   launch_scripts/make_warm_start.sh [SECONDS]
#
# Needs target/release/feed_sim (cargo build --release; FEED_BIN_DIR overrides the directory) and
# the test venv's Python with the mcap readers (bash tests/setup_python.sh) to read θ from the bag.
# feed_sim is deterministic: the same build and inputs give the same numbers.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
seconds=${1:-60}
bin=${FEED_BIN_DIR:-$root/target/release}
python=$root/.venv/bin/python
out=$here/params/warm_start.yaml

[ -x "$bin/feed_sim" ] || { echo "make_warm_start: $bin/feed_sim missing: run cargo build --release" >&2; exit 1; }
[ -x "$python" ] || { echo "make_warm_start: $python missing: run bash tests/setup_python.sh" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$bin/feed_sim" --set feed_controller.controller=mrac --set feed_controller.mrac.structure=relative_degree_3 \
    --duration "$seconds" --bag "$work/bag" --summary "$work/summary.json" >"$work/table.txt" \
    || { echo "make_warm_start: feed_sim failed" >&2; exit 1; }

"$python" - "$work/bag" "$out" "$seconds" "$work/table.txt" <<'EOF'
import glob, sys
from mcap_ros2.reader import read_ros2_messages

bag, out, seconds, table = sys.argv[1:]
last = None
for m in read_ros2_messages(sorted(glob.glob(f'{bag}/*.mcap'))[0], topics=['/feed/controller_state']):
    last = m.ros_msg
if last is None or last.controller != 'mrac' or len(last.theta) != 6:
    sys.exit('make_warm_start: no MRAC relative_degree_3 controller_state in the bag')
stamp = last.header.stamp.sec + last.header.stamp.nanosec * 1e-9
theta = ', '.join(repr(float(x)) for x in last.theta)
lines = [l for l in open(table).read().splitlines() if l.startswith(('model error', 'tracking error'))]
text = f"""# MRAC (relative_degree_3) warm start: starts in MRAC from the θ and ρ it had converged to,
# instead of θ = 0 and ρ = half the true value, so the start-up transient of the adaptation is gone.
# How it was produced (generated file: edit the script, not this file):
#   launch_scripts/make_warm_start.sh {seconds}
# which ran
#   feed_sim --set feed_controller.controller=mrac --set feed_controller.mrac.structure=relative_degree_3 \\
#            --duration {seconds} --bag DIR
# (paper.yaml, friction on, the paper's 2 Hz / 50 mm sine) and read θ and ρ of the last
# feed/controller_state in the bag (t = {stamp:.3f} s). That run's last 2 s:
""" + ''.join(f'#   {l.strip()}\n' for l in lines) + f"""# The values belong to this plant, this reference model and this structure: with another
# structure the length of θ differs and the node refuses the file.
/**/feed_controller:
  ros__parameters:
    controller: mrac
    mrac:
      structure: relative_degree_3
      theta_initial: [{theta}]
      rd3:
        rho_initial: {float(last.rho)!r}
"""
open(out, 'w').write(text)
print(f'wrote {out}: θ = [{theta}], ρ = {float(last.rho)!r}')
EOF
