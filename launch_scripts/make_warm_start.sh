#!/usr/bin/env bash
# Regenerates launch_scripts/params/warm_start.yaml: runs the MRAC (relative_degree_3, the
# default structure) offline with feed_sim on the paper's design (paper.yaml, friction on) and
# the paper's 2 Hz / 50 mm sine for SECONDS (default 300) of simulated time, records the run as a
# bag, and writes θ and ρ of the last controller_state into the params file. Then it measures the
# effect (20 s of MRAC from the controller's default start and from the file; model error RMS of
# each) and writes both numbers into the file's header.
#
#   launch_scripts/make_warm_start.sh [SECONDS]
#
# Needs target/release/feed_sim (cargo build --release; FEED_BIN_DIR overrides the directory) and
# the test venv's Python with the mcap readers (bash tests/setup_python.sh) to read θ from the bag.
# feed_sim is deterministic: the same build and inputs give the same numbers.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
seconds=${1:-300}
bin=${FEED_BIN_DIR:-$root/target/release}
python=$root/.venv/bin/python
out=$here/params/warm_start.yaml

[ -x "$bin/feed_sim" ] || { echo "make_warm_start: $bin/feed_sim missing: run cargo build --release" >&2; exit 1; }
[ -x "$python" ] || { echo "make_warm_start: $python missing: run bash tests/setup_python.sh" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$bin/feed_sim" --set feed_controller.controller=mrac --set feed_controller.mrac.structure=relative_degree_3 \
    --duration "$seconds" --bag "$work/bag" >"$work/table.txt" \
    || { echo "make_warm_start: feed_sim failed" >&2; exit 1; }

# model_error_rms [ARGS...]: model error RMS [mm] over 20 s of MRAC from t = 0.
model_error_rms() {
    "$bin/feed_sim" --set feed_controller.controller=mrac "$@" --duration 20 --summary "$work/cmp.json" >/dev/null \
        || { echo "make_warm_start: feed_sim (comparison run) failed" >&2; exit 1; }
    "$python" -c 'import json, sys; s = json.load(open(sys.argv[1])); print("%.4f" % (s["segments"][-1]["model_error_m"]["rms"] * 1e3))' \
        "$work/cmp.json"
}
default_rms=$(model_error_rms)

cat >"$work/write.py" <<'PY'
import glob, sys
from mcap_ros2.reader import read_ros2_messages

bag, out, seconds, table, default_rms = sys.argv[1:]
states = [m.ros_msg for m in read_ros2_messages(sorted(glob.glob(f'{bag}/*.mcap'))[0], topics=['/feed/controller_state'])]
if not states or states[-1].controller != 'mrac' or len(states[-1].theta) != 6:
    sys.exit('make_warm_start: no MRAC relative_degree_3 controller_state in the bag')
first, half, last = states[0], states[len(states) // 2], states[-1]
t = lambda s: s.header.stamp.sec + s.header.stamp.nanosec * 1e-9
fmt = lambda v: '[' + ', '.join(f'{x:.5g}' for x in v) + ']'
theta = ', '.join(repr(float(x)) for x in last.theta)
lines = [l.strip() for l in open(table).read().splitlines() if l.startswith(('model error', 'tracking error'))]
header = [
    'MRAC (relative_degree_3) warm start from adapted parameters: θ and ρ as the adaptation left',
    f'them after {seconds} s on the simulated plant with friction, instead of the controller\'s default',
    'start (θ*, ρ* matching the nominal frictionless model: mrac.rd3.warm_start_from_model) or the',
    'paper\'s θ(0) = 0 (mrac.rd3.warm_start_from_model: false; that one has not converged after 60 s).',
    'Generated file: edit launch_scripts/make_warm_start.sh, not this file. Reproduce with',
    f'  launch_scripts/make_warm_start.sh {seconds}',
    'which ran',
    '  feed_sim --set feed_controller.controller=mrac --set feed_controller.mrac.structure=relative_degree_3 \\',
    f'           --duration {seconds} --bag DIR',
    '(paper.yaml, friction on, the paper\'s 2 Hz / 50 mm sine) and read θ and ρ of the last',
    f'feed/controller_state in the bag. θ and ρ over that run:',
    *[f'  t = {t(s):7.3f} s: θ = {fmt(s.theta)}, ρ = {s.rho:.5g}' for s in (first, half, last)],
    'θ3 still creeps slowly: "converged" means the model error hardly shrinks any more.',
    'That run\'s last 2 s (feed_sim table):',
    *[f'  {l}' for l in lines],
    f'Effect, 20 s of feed_sim MRAC from t = 0: model error RMS {default_rms} mm from the default start,',
    'CHECK_RMS mm from this file.',
    'The values belong to this plant, this reference model and this structure: with another',
    'structure the length of θ differs and the node refuses the file.',
]
body = f"""/**/feed_controller:
  ros__parameters:
    controller: mrac
    mrac:
      structure: relative_degree_3
      theta_initial: [{theta}]
      rd3:
        rho_initial: {float(last.rho)!r}
"""
open(out, 'w').write(''.join(f'# {h}\n' for h in header) + body)
print(f'wrote {out}: θ = [{theta}], ρ = {float(last.rho)!r}')
PY
"$python" "$work/write.py" "$work/bag" "$out" "$seconds" "$work/table.txt" "$default_rms"
file_rms=$(model_error_rms --params-file "$out")
sed -i "s/^# CHECK_RMS mm from this file\./# $file_rms mm from this file./" "$out"
echo "model error RMS over 20 s of MRAC: default start $default_rms mm, warm_start.yaml $file_rms mm"
