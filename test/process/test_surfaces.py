"""
What a user meets first (issue 23): the node's parameter file and every tool's --help.

Before: a misspelt parameter in the node's --params-file was silently ignored (the node ran
on the default), and ``trb_spectra_node --help`` started a recording node.
"""
from pathlib import Path
import re
import subprocess
import sys

import pytest

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[2]


def _node(*args, timeout=60):
    return subprocess.run([str(BIN / 'trb_spectra_node'), *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize('block', ['/**', 'trb_spectra', '/trb_spectra', '/**/trb_spectra'])
def test_a_misspelt_parameter_in_the_nodes_file_stops_it_with_a_did_you_mean(tmp_path, block):
    f = tmp_path / 'case.yaml'
    f.write_text(f'{block}:\n  ros__parameters:\n    fastener:\n'
                 '      stifness_n_per_m: 3.0e+7\n')
    r = _node('--ros-args', '--params-file', str(f))
    assert r.returncode == 2
    (line,) = r.stderr.strip().splitlines()
    assert line == (f'trb_spectra_node: error: {f}: {block}: unknown parameter '
                    "'fastener.stifness_n_per_m'; did you mean "
                    "'fastener.stiffness_n_per_m'? (the node would run without it)")


def test_blocks_of_other_nodes_and_rclpys_own_keys_are_left_alone(tmp_path):
    # another node's block is not ours to judge; use_sim_time and qos_overrides are rclpy's
    f = tmp_path / 'shared.yaml'
    f.write_text('other_node:\n  ros__parameters:\n    anything: 1\n'
                 '/line2/bridge_b/trb_spectra:\n  ros__parameters:\n    typo: 1\n'
                 '/**:\n  ros__parameters:\n    use_sim_time: false\n'
                 '    qos_overrides:\n      /speed:\n        subscription:\n'
                 '          depth: 5\n')
    from trb_ros.ros.launch import check_params_files as _check_params_files
    argv = ['trb_spectra_node', '--ros-args', '--params-file', str(f), '-r',
            '__ns:=/line1/bridge_a']
    assert _check_params_files(argv) == ''
    argv[-1] = '__ns:=/line2/bridge_b'            # now that block is this node's
    assert "unknown parameter 'typo'" in _check_params_files(argv)


@pytest.mark.parametrize('program', ['trb_spectra_node', 'trb_spectra_fleet'])
def test_a_misspelt_p_on_the_command_line_stops_it_with_a_did_you_mean(program):
    # issue 33: `-p fastener.stifness_n_per_m:=3.0e+7` was taken without a word (rcl sets an
    # undeclared -p nowhere); now it is refused as the same typo in a file is
    fleet = ['--sections', str(ROOT / 'config' / 'fleets' / 'line1_example.yaml'),
             '--processes', '1'] if program == 'trb_spectra_fleet' else []
    r = subprocess.run([str(BIN / program), *fleet, '--ros-args', '-p',
                        'fastener.stifness_n_per_m:=3.0e+7'], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2
    (line,) = r.stderr.strip().splitlines()
    assert line == (f'{program}: error: --ros-args -p: unknown parameter '
                    "'fastener.stifness_n_per_m'; did you mean "
                    "'fastener.stiffness_n_per_m'? (the node would run without it)")


def test_a_wrong_type_on_the_command_line_stops_the_node_in_one_line():
    r = _node('--ros-args', '-p', 'fastener.stiffness_n_per_m:=abc', '-p',
              'record.enabled:=false')
    assert r.returncode == 2
    assert r.stderr.strip() == ('trb_spectra_node: error: parameter fastener.stiffness_n_per_m '
                                "= 'abc' given as string; allowed: [100000, 1e+11] N/m")


def test_command_line_parameters_are_read_as_rcl_reads_them():
    from trb_ros.ros.launch import check_cli_parameters, cli_parameters
    argv = ['trb_spectra_node', '--ros-args', '-p', 'fastener.stiffness_n_per_m:=3.0e7',
            '--param', 'measure.acceleration:=[rail, bridge]', '-p', 'other:typo:=1',
            '-p', 'trb_spectra:fastener.slope:=0.2', '-p', 'use_sim_time:=true',
            '-r', '__node:=span_a', '-p', 'span_a:identify.passages:=3']
    assert cli_parameters(argv) == {'fastener.stiffness_n_per_m': 3.0e7,       # a double
                                    'measure.acceleration': ['rail', 'bridge'],
                                    'fastener.slope': 0.2, 'use_sim_time': True,
                                    'identify.passages': 3}
    assert check_cli_parameters(argv) == ''          # another node's -p is not ours to judge


def _console_scripts():
    text = (ROOT / 'setup.py').read_text()
    return re.findall(r"'([\w-]+) = [\w.]+:main'", text)


@pytest.mark.slow
@pytest.mark.parametrize('script', _console_scripts())
def test_every_console_script_answers_help_and_version_without_starting_ros(script):
    from trb_ros import __version__
    for flag in ('--help', '--version'):
        r = subprocess.run([str(BIN / script), flag], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, (script, flag, r.stderr)
        assert 'Traceback' not in r.stderr
        if flag == '--version':
            assert r.stdout.strip() == f'{script} {__version__}'
        else:
            assert r.stdout.startswith(f'usage: {script}')
            assert 'recording to' not in r.stdout + r.stderr     # no node started


def test_the_node_refuses_arguments_before_ros_args():
    r = _node('--bogus')
    assert r.returncode == 2
    assert r.stderr.strip() == ('trb_spectra_node: error: unrecognized arguments: --bogus '
                                '(ROS arguments go after --ros-args; see --help)')


WITHOUT_ROS2 = (ROOT / 'docs' / 'without-ros2.md').read_text()


@pytest.mark.slow
def test_the_probe_script_of_docs_does_what_ros2_topic_echo_and_param_do(ros, tmp_path):
    # docs/without-ros2.md gives the ros2 commands' counterparts; its script, run as written
    # against a node in its own process
    import processes
    from test_node_process import start_node, stop
    script = re.search(r'<!-- begin probe.*?```python\n(.*?)```', WITHOUT_ROS2, re.S).group(1)
    path = tmp_path / 'trb_probe.py'
    path.write_text(script)
    proc = start_node(record_dir=str(tmp_path / 'rec'))
    try:
        def probe(*args):
            return subprocess.run([sys.executable, str(path), *args], capture_output=True,
                                  text=True, timeout=120)
        r = probe('echo')
        assert r.returncode == 0, r.stderr
        lines = r.stdout.strip().splitlines()
        assert len(lines) == 10 and ' CS car_body band RMS (m/s^2): ' in lines[0]
        r = probe('set', 'fastener.stiffness_n_per_m', '3.0e+7')
        assert r.stdout.strip() == 'set', (
            r.stderr[-2000:], processes.commands(processes.on_our_graph()))
        r = probe('get', 'fastener.stiffness_n_per_m')
        assert r.stdout.strip() == '30000000.0', (
            r.stderr[-2000:], processes.commands(processes.on_our_graph()))
        refused = probe('set', 'fastener.loss_factor', '7').stdout.strip()
        assert refused.startswith('refused: fastener.loss_factor = 7 is out of range')
        r = probe('get', 'fastener.stifness_n_per_m')           # issue 33: was a traceback
        assert r.returncode == 1 and 'Traceback' not in r.stderr
        assert r.stderr.strip() == 'fastener.stifness_n_per_m: not a parameter of /trb_spectra'
    finally:
        code, _, err = stop(proc)
    assert code == 0, err[-2000:]


def test_trb_publish_sends_every_input_the_node_takes(ros, tmp_path):
    # issue 33: without a ros2 CLI there was no documented way to publish an input; each
    # line of docs/without-ros2.md's table, run against a node on a line
    from trb_ros.testing import start_node
    node = start_node(ros, tmp_path / 'rec', **{'section.chainage_m': 1000.0})
    csv = ROOT / 'test' / 'data' / 'fe_passages' / 'k0_40_slope_0.1306.csv'
    commands = re.findall(r'`\.venv/bin/(trb-publish [^`]*)`', WITHOUT_ROS2)
    assert [c.split()[1] for c in commands] == ['speed', 'fastener', 'roughness', 'position',
                                                'passage']

    def run(command):
        args = command.replace('PASSAGES.csv', str(csv)).replace(' [--passage ID]',
                                                                 ' --passage 60kmh').split()
        proc = subprocess.Popen([str(BIN / args[0]), *args[1:]], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert ros.spin_until(lambda: proc.poll() is not None, 60)
        out, err = proc.communicate()
        assert proc.returncode == 0, err
        assert 'XMLPARSER' not in err, err           # Fast DDS took trb-publish's profile
        return out.strip()
    watch = ros.node('speed_watch')

    def subscribers():
        return sorted(f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                      for i in watch.get_subscriptions_info_by_topic('/speed'))
    # the node's is the only one (a CI run saw 2, likely a node an earlier test's failed start-up
    # left in this process: say whose, should one come again)
    import processes
    assert ros.spin_until(lambda: subscribers() == ['/trb_spectra'], 20), (
        subscribers(), processes.commands(processes.on_our_graph()))
    assert run(commands[0]) == 'trb-publish: sent speed 19.5 m/s on /speed (1 subscriber)'
    assert ros.spin_until(lambda: node.section.speed_mps == 19.5, 10)
    run(commands[1])
    assert ros.spin_until(lambda: node.get_parameter('fastener.slope').value == 0.2, 10)
    assert node.get_parameter('fastener.stiffness_n_per_m').value == 3.0e+7
    run(commands[2])
    assert ros.spin_until(lambda: list(node.get_parameter(
        'excitation.measured_level_db').value) == [0.0, 5.0, 8.0], 10)
    run(commands[3])
    assert ros.spin_until(lambda: node.section.holds('T1'), 10)
    assert run(commands[4]).startswith('trb-publish: sent 1 measured passage(s) on '
                                       '/measured_vibration')
    assert ros.spin_until(lambda: node.health.measured.count == 1, 10)
    assert node.health.rejected == 0, node.health.last_rejection


def test_the_foxglove_index_table_is_the_band_levels_layout():
    from trb_ros.model import compute_spectra, TRBParameters
    from trb_ros.ros import messages
    result = compute_spectra(TRBParameters())
    msg = messages.band_levels_message(result)
    rows = re.findall(r'^\| (\d+) \| (\w+) \| (\w+) \| (\w+) \|$', WITHOUT_ROS2, re.M)
    assert len(rows) == len(msg.data) == 30
    for i, m, c, b in rows:
        assert msg.data[int(i)] == result.band(m, c, b)['rms_m_s2'], (i, m, c, b)


@pytest.mark.parametrize('arg', ['section.chainage_m:=x', 'record.max_total_bytes:=lots',
                                 'record.enabled:=3'])
def test_a_start_up_value_of_the_wrong_type_on_the_command_line_is_one_line(tmp_path, arg):
    # issue 32: -p section.chainage_m:=x started the node on the default (off the line)
    r = _node('--ros-args', '-p', arg, '-p', f'record.directory:={tmp_path}')
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    name = arg.split(':=')[0]
    assert line.startswith(f'trb_spectra_node: error: parameter {name} = '), line
    assert ' given as string' in line or ' given as integer' in line, line
    assert 'allowed: ' in line and 'Traceback' not in r.stderr
