"""Checks of launch_scripts/feed_axis.launch.py and the params files in launch_scripts/params/.

`ros2 launch` (the launch and launch_ros packages) is not installable here: it is not on PyPI. So
these tests never import the launch file (its imports would fail). They read it instead and work
out what it would do, with launch's documented semantics for the few substitutions it uses
(LaunchConfiguration = the argument's text, PythonExpression = eval of the concatenated parts,
ParameterValue(value_type=bool) = the YAML reading of the text, IfCondition = 'true'/'false'):

- the file compiles (py_compile);
- from its AST: the launch arguments it declares and uses, that every path it builds from its own
  location exists, that every executable it starts exists in the bin directory after the build
  and that each node keeps its default name (so params-file sections match);
- what the arguments do: `use_sim_time` puts the plant in lockstep and the other nodes on /clock,
  `record:=false` leaves the recorder out, evaluated from the file's own expressions;
- the nodes start and run with the command line launch_ros would give them for those arguments
  (`--ros-args -r __node:=NAME -r __ns:=NS --params-file FILE --params-file <the dict parameters,
  as a params file keyed by the node's name>`), answer their parameter services, run the loop in
  the mode the launch file chose, and exit 0 on SIGINT: this emulates the launch, on a private
  ROS_DOMAIN_ID;
- every params file parses, names only known nodes, and validates against both nodes' own
  parameter tables (`feed_sim --params-file F --duration 0.1` exits 0; unknown names, wrong
  types and out-of-range values make it fail).

Needs `cargo build --release` first (tests/run.sh does it); FEED_BIN_DIR overrides target/release.
"""

import ast
import os
import py_compile
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
LAUNCH_DIR = ROOT / 'launch_scripts'
LAUNCH_FILE = LAUNCH_DIR / 'feed_axis.launch.py'
PARAMS_DIR = LAUNCH_DIR / 'params'
BIN_DIR = Path(os.environ.get('FEED_BIN_DIR') or ROOT / 'target' / 'release')
NODE_NAMES = ('feed_plant_sim', 'feed_controller', 'feed_recorder')
# Domain of the launch emulation; 0-101 and 215-232 are valid. Not 42 (the demo's default).
TEST_DOMAIN = os.environ.get('FEED_LAUNCH_TEST_DOMAIN_ID', '97')

PARAMS_FILES = sorted(PARAMS_DIR.glob('*.yaml'))
EXPECTED_VARIANTS = {'paper', 'mrac_rd3', 'mrac_paper', 'no_friction', 'rate_2khz', 'warm_start', 'robustness'}


def tree():
    return ast.parse(LAUNCH_FILE.read_text(), filename=str(LAUNCH_FILE))


def calls(t, name):
    """Every call of a function or class called `name` (plain or attribute)."""
    out = []
    for n in ast.walk(t):
        if isinstance(n, ast.Call):
            f = n.func
            if (isinstance(f, ast.Name) and f.id == name) or (isinstance(f, ast.Attribute) and f.attr == name):
                out.append(n)
    return out


def kwarg(call, name):
    return next((k.value for k in call.keywords if k.arg == name), None)


def module_assignment(t, name):
    for n in t.body:
        if isinstance(n, ast.Assign) and any(isinstance(x, ast.Name) and x.id == name for x in n.targets):
            return n.value
    raise AssertionError(f'{LAUNCH_FILE.name} assigns no module-level {name}')


def need_bin(name):
    path = BIN_DIR / name
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.fail(f'{path} missing: run `cargo build --release` first (or set FEED_BIN_DIR)')
    return path


# ---------------------------------------------------------------- the launch file itself

def test_launch_file_compiles(tmp_path):
    py_compile.compile(str(LAUNCH_FILE), cfile=str(tmp_path / 'launch.pyc'), doraise=True)


def test_declares_the_arguments_it_uses():
    t = tree()
    declared = {ast.literal_eval(c.args[0]) for c in calls(t, 'DeclareLaunchArgument')}
    used = {ast.literal_eval(c.args[0]) for c in calls(t, 'LaunchConfiguration')}
    assert {'params_file', 'namespace', 'use_sim_time', 'bin_dir'} <= declared
    assert used <= declared, f'used but not declared: {used - declared}'
    assert declared <= used, f'declared but never used: {declared - used}'
    fn = [n for n in t.body if isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description']
    assert fn, 'no generate_launch_description()'


def test_paths_built_from_its_own_location_exist():
    """Every os.path.join(LAUNCH_DIR | REPO_DIR, 'literal', ...) names an existing path (the bin
    directory too: after the build)."""
    bases = {'LAUNCH_DIR': LAUNCH_DIR, 'REPO_DIR': ROOT}
    found = []
    for c in calls(tree(), 'join'):
        if c.args and isinstance(c.args[0], ast.Name) and c.args[0].id in bases:
            parts = [ast.literal_eval(a) for a in c.args[1:]]
            found.append(bases[c.args[0].id].joinpath(*parts))
    assert LAUNCH_DIR / 'params' / 'paper.yaml' in found
    assert ROOT / 'target' / 'release' in found
    for p in found:
        assert p.exists(), f'{LAUNCH_FILE.name} names {p}, which does not exist'


def launch_nodes():
    """(executable, name, dict parameter keys, Node call) of every Node action."""
    out = []
    for c in calls(tree(), 'Node'):
        exe = kwarg(c, 'executable')
        assert isinstance(exe, ast.Call) and exe.func.id == 'PathJoinSubstitution', 'executable must be bin_dir/<name>'
        parts = exe.args[0].elts
        assert isinstance(parts[0], ast.Name) and parts[0].id == 'bin_dir'
        exe_name = ast.literal_eval(parts[1])
        name = ast.literal_eval(kwarg(c, 'name'))
        params = kwarg(c, 'parameters')
        keys = []
        for item in params.elts:
            if isinstance(item, ast.Dict):
                keys += [ast.literal_eval(k) for k in item.keys]
        out.append((exe_name, name, keys, c))
    return out


def test_every_executable_exists_and_keeps_its_node_name():
    nodes = launch_nodes()
    assert tuple(n[0] for n in nodes) == NODE_NAMES
    assert ast.literal_eval(module_assignment(tree(), 'NODES')) == NODE_NAMES
    for exe, name, _, call in nodes:
        need_bin(exe)
        assert name == exe, 'the params files key their sections by the default node name'
        assert isinstance(kwarg(call, 'namespace'), ast.Name)


# ---------------------------------------------------------------- emulating the launch

def launch_function():
    return next(n for n in tree().body if isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description')


def local_assignments():
    """name -> expression of every plain assignment in generate_launch_description()."""
    out = {}
    for n in ast.walk(launch_function()):
        if isinstance(n, ast.Assign) and len(n.targets) == 1 and isinstance(n.targets[0], ast.Name):
            out[n.targets[0].id] = n.value
    return out


def evaluate(expr, args):
    """What launch makes of `expr` (a substitution, a parameter value or a condition of the launch
    file) for the launch arguments `args` (name -> text, as on the ros2 launch command line)."""
    if isinstance(expr, ast.Constant):
        return expr.value
    if isinstance(expr, ast.Name):
        return evaluate(local_assignments()[expr.id], args)
    assert isinstance(expr, ast.Call) and isinstance(expr.func, ast.Name), f'unexpected {ast.dump(expr)}'
    kind = expr.func.id
    if kind == 'LaunchConfiguration':
        return args[ast.literal_eval(expr.args[0])]
    if kind == 'PythonExpression':
        # launch: perform every substitution, concatenate, eval().
        return eval(''.join(str(evaluate(part, args)) for part in expr.args[0].elts))  # noqa: S307
    if kind == 'ParameterValue':
        value_type = kwarg(expr, 'value_type')
        assert isinstance(value_type, ast.Name) and value_type.id == 'bool'
        value = yaml.safe_load(evaluate(expr.args[0], args))
        assert isinstance(value, bool), f'{value!r} is no bool: launch_ros would refuse it'
        return value
    if kind == 'IfCondition':
        text = str(evaluate(expr.args[0], args)).lower()
        assert text in ('true', 'false', '1', '0'), f'IfCondition refuses {text!r}'
        return text in ('true', '1')
    raise AssertionError(f'the test does not know what launch makes of {kind}()')


def launch_arguments(**given):
    """Every declared launch argument: its default, overridden by `given`."""
    args = {}
    for c in calls(tree(), 'DeclareLaunchArgument'):
        default = kwarg(c, 'default_value')
        name = ast.literal_eval(c.args[0])
        choices = kwarg(c, 'choices')
        if isinstance(default, ast.Constant):
            args[name] = default.value
        if name in given and choices is not None:
            assert given[name] in ast.literal_eval(choices), f'{name}:={given[name]} is not one of its choices'
    unknown = set(given) - {ast.literal_eval(c.args[0]) for c in calls(tree(), 'DeclareLaunchArgument')}
    assert not unknown, f'not launch arguments: {unknown}'
    return dict(args, **given)


def launched(args):
    """(executable, name, {dict parameter: value}) of every node the launch starts for `args`."""
    out = []
    for exe, name, _, call in launch_nodes():
        condition = kwarg(call, 'condition')
        if condition is not None and not evaluate(condition, args):
            continue
        values = {}
        for item in kwarg(call, 'parameters').elts:
            if isinstance(item, ast.Dict):
                values.update({ast.literal_eval(k): evaluate(v, args) for k, v in zip(item.keys, item.values)})
        out.append((exe, name, values))
    return out


def test_use_sim_time_puts_the_plant_in_lockstep_and_the_others_on_its_clock():
    for text, mode, sim in (('false', 'realtime', False), ('true', 'lockstep', True)):
        nodes = {name: values for _, name, values in launched(launch_arguments(use_sim_time=text, bag_dir='/b'))}
        assert nodes['feed_plant_sim'] == {'mode': mode}, 'the plant is the clock source, never on sim time'
        assert nodes['feed_controller'] == {'use_sim_time': sim}
        assert nodes['feed_recorder'] == {'use_sim_time': sim, 'output': '/b'}


def test_plant_mode_overrides_the_mode_use_sim_time_implies():
    for sim, given, mode in (('false', 'lockstep', 'lockstep'), ('true', 'realtime', 'realtime'), ('false', '', 'realtime')):
        nodes = {name: values for _, name, values in launched(launch_arguments(use_sim_time=sim, plant_mode=given))}
        assert nodes['feed_plant_sim'] == {'mode': mode}, (sim, given)
        assert nodes['feed_controller'] == {'use_sim_time': sim == 'true'}
    with pytest.raises(AssertionError):
        launch_arguments(plant_mode='fast')


def test_record_false_leaves_the_recorder_out():
    assert [n for _, n, _ in launched(launch_arguments())] == list(NODE_NAMES)
    assert [n for _, n, _ in launched(launch_arguments(record='false'))] == ['feed_plant_sim', 'feed_controller']
    with pytest.raises(AssertionError):
        launch_arguments(record='maybe')


def run_feedctl(*args, timeout_s=3.0):
    return subprocess.run([str(need_bin('feedctl')), '--timeout', str(timeout_s), *args], capture_output=True,
                          text=True, timeout=timeout_s + 10, env=dict(os.environ, ROS_DOMAIN_ID=TEST_DOMAIN))


def wait_until(what, probe, procs, limit_s=30.0):
    deadline = time.monotonic() + limit_s
    while True:
        for name, (p, log) in procs.items():
            if p.poll() is not None:
                pytest.fail(f'{name} exited with {p.returncode} while waiting for {what}:\n{log.read_text()[-3000:]}')
        result = probe()
        if result.returncode == 0:
            return result
        if time.monotonic() > deadline:
            pytest.fail(f'timed out waiting for {what}: {result.stderr[-2000:]}')


def start_launched(args, tmp_path, env, procs, params_file=PARAMS_DIR / 'paper.yaml'):
    """Starts every node the launch file starts for `args`, with the command line launch_ros
    would give it; adds `{name: (process, log)}` to `procs` (the namespace prefixes the key)."""
    namespace = args['namespace']
    for exe, name, values in launched(args):
        # launch_ros writes dict parameters to a temporary params file keyed by the node's
        # fully qualified name (name and namespace are both given), then passes the files in order.
        fq_name = f'{namespace}/{name}' if namespace else f'/{name}'
        tag = fq_name.strip('/').replace('/', '_')
        dict_file = tmp_path / f'{tag}.dict.yaml'
        dict_file.write_text(yaml.safe_dump({fq_name: {'ros__parameters': values}}))
        cmd = [str(need_bin(exe)), '--ros-args', '-r', f'__node:={name}']
        if namespace:
            cmd += ['-r', f'__ns:={namespace}']
        cmd += ['--params-file', str(params_file), '--params-file', str(dict_file)]
        log = tmp_path / f'{tag}.log'
        procs[fq_name if namespace else name] = (
            subprocess.Popen(cmd, stdout=log.open('w'), stderr=subprocess.STDOUT, env=env), log)


def stop_launched(procs):
    """SIGINT in the launch file's reverse order, as ros2 launch does on Ctrl-C; the exit codes."""
    for name in reversed(list(procs)):
        procs[name][0].send_signal(signal.SIGINT)
    codes = {}
    for name, (p, log) in procs.items():
        try:
            codes[name] = p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            codes[name] = 'killed after 15 s'
    return codes


@pytest.mark.parametrize('namespace,use_sim_time', [('', 'false'), ('/launch_test', 'false'), ('', 'true')])
def test_nodes_run_with_the_command_lines_launch_would_give(tmp_path, namespace, use_sim_time):
    env = dict(os.environ, ROS_DOMAIN_ID=TEST_DOMAIN)
    bag = tmp_path / 'bag'
    args = launch_arguments(namespace=namespace, use_sim_time=use_sim_time, bag_dir=str(bag))
    procs = {}
    try:
        start_launched(args, tmp_path, env, procs)

        ns = ['--namespace', namespace] if namespace else []
        mode = 'lockstep' if use_sim_time == 'true' else 'realtime'
        got = wait_until('the plant parameter service',
                         lambda: run_feedctl(*ns, 'param', 'get', 'feed_plant_sim', 'mode'), procs)
        assert mode in got.stdout, got.stdout
        got = wait_until('the controller parameter service',
                         lambda: run_feedctl(*ns, 'param', 'get', 'feed_controller', 'use_sim_time'), procs)
        assert ('True' if use_sim_time == 'true' else 'False') in got.stdout, got.stdout
        got = wait_until('the controller parameter service',
                         lambda: run_feedctl(*ns, 'param', 'get', 'feed_controller', 'controller'), procs)
        assert 'pole_placement' in got.stdout
        wait_until('feed/controller_state', lambda: run_feedctl(*ns, 'echo', 'state', '--count', '1', '--json'), procs)
        wait_until('the recorder', lambda: run_feedctl(*ns, 'param', 'get', 'feed_recorder', 'output'), procs)
    finally:
        codes = stop_launched(procs)
    for name, (_, log) in procs.items():
        assert codes[name] == 0, f'{name} exited {codes[name]} on SIGINT:\n{log.read_text()[-3000:]}'
    assert (bag / 'metadata.yaml').is_file(), 'the recorder wrote no bag'


# ---------------------------------------------------------------- params files

def test_every_variant_is_there():
    assert {p.stem for p in PARAMS_FILES} >= EXPECTED_VARIANTS


def section_node(key):
    """The node a params-file section applies to ('*' for every node), or None if unknown."""
    if key == '/**':
        return '*'
    name = key.rsplit('/', 1)[-1]
    prefix = key[: -len(name)]
    if prefix in ('', '/', '/**/'):
        return name if name in NODE_NAMES else None
    return None


@pytest.mark.parametrize('path', PARAMS_FILES, ids=lambda p: p.name)
def test_params_file_sections_are_known_nodes(path):
    doc = yaml.safe_load(path.read_text())
    assert isinstance(doc, dict) and doc, f'{path.name}: not a mapping of node sections'
    for key, body in doc.items():
        node = section_node(key)
        assert node is not None, f'{path.name}: section {key!r} names no node of the feed axis ({NODE_NAMES})'
        assert isinstance(body, dict) and set(body) == {'ros__parameters'}, f'{path.name}: {key}: only ros__parameters'
        assert node != 'feed_recorder', f'{path.name}: feed_recorder settings belong on the command line'
    text = path.read_text()
    assert text.lstrip().startswith('#'), f'{path.name}: starts with a comment saying what it is'


@pytest.mark.parametrize('path', PARAMS_FILES, ids=lambda p: p.name)
def test_params_file_validates_with_feed_sim(path, tmp_path):
    summary = tmp_path / 'summary.json'
    r = subprocess.run([str(need_bin('feed_sim')), '--params-file', str(path), '--duration', '0.1',
                        '--summary', str(summary)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f'{path.name} refused: {r.stderr}'
    assert summary.is_file()


def test_feed_sim_validation_catches_bad_files(tmp_path):
    """The check above is not vacuous: a misspelt name, a wrong type or a bad value fails."""
    bad = {
        'unknown name': 'feed_plant_sim:\n  ros__parameters:\n    friction:\n      colomb: 0.1\n',
        'wrong type': 'feed_controller:\n  ros__parameters:\n    rate_hz: fast\n',
        'out of range': 'feed_controller:\n  ros__parameters:\n    controller: pid\n',
        'theta length': '/**/feed_controller:\n  ros__parameters:\n    mrac:\n      structure: paper\n'
                        '      theta_initial: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]\n',
    }
    for what, text in bad.items():
        f = tmp_path / 'bad.yaml'
        f.write_text(text)
        r = subprocess.run([str(need_bin('feed_sim')), '--params-file', str(f), '--duration', '0.1'],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode != 0, f'{what}: feed_sim accepted {text!r}'


def test_variants_say_what_they_set():
    """Spot checks that each variant sets what its name promises (with the loaded YAML)."""
    def section(doc, node):
        for key, body in doc.items():
            if section_node(key) == node:
                return body['ros__parameters']
        return {}
    load = lambda n: yaml.safe_load((PARAMS_DIR / f'{n}.yaml').read_text())
    c = section(load('mrac_rd3'), 'feed_controller')
    assert c['controller'] == 'mrac' and c['mrac']['structure'] == 'relative_degree_3'
    c = section(load('mrac_paper'), 'feed_controller')
    assert c['controller'] == 'mrac' and c['mrac']['structure'] == 'paper'
    p = section(load('no_friction'), 'feed_plant_sim')
    assert p['friction']['coulomb'] == 0 and p['friction']['stribeck'] == 0
    doc = load('rate_2khz')
    assert section(doc, 'feed_controller')['rate_hz'] == 2000 and section(doc, 'feed_plant_sim')['rate_hz'] == 2000
    p = section(load('robustness'), 'feed_plant_sim')
    assert p['gain_scale'] == 1.3 and p['damping_scale'] == 0.7
    c = section(load('warm_start'), 'feed_controller')
    theta = c['mrac']['theta_initial']
    assert c['controller'] == 'mrac' and len(theta) in (4, 6) and any(abs(x) > 0 for x in theta)
