"""The docs tell what the code declares, and the repository stands on its own."""
from pathlib import Path
import re
import subprocess
import sys

import pytest

from trb_ros.ros.interface import TOPICS
from trb_ros.ros.settings import parameter_tables

DOCS = Path(__file__).parents[2] / 'docs'
PARAMETERS = (DOCS / 'parameters.md').read_text()
NODE = (DOCS / 'node.md').read_text()


def test_parameter_tables_are_the_declarations():
    # docs/parameters.md's tables are the output of `trb-spectra --list-parameters --markdown`
    m = re.search(r'<!-- begin parameters.*?-->\n(.*?)\n<!-- end parameters -->', PARAMETERS, re.S)
    assert m, 'docs/parameters.md has no generated parameter tables'
    assert m.group(1).strip() == parameter_tables(markdown=True).strip(), (
        'docs/parameters.md and the declarations disagree: paste `trb-spectra --list-parameters '
        '--markdown` between the markers')


def test_node_topic_table_names_every_topic_with_its_type():
    m = re.search(r'<!-- begin topics.*?-->\n(.*?)\n<!-- end topics -->', NODE, re.S)
    assert m, 'docs/node.md has no topic table'
    rows = [r for r in m.group(1).splitlines() if r.startswith('| ') and '`' in r]
    found = {}
    for r in rows:
        cells = [c.strip() for c in r.strip('|').split('|')]
        found[cells[1].strip('`')] = cells[2].strip('`')
    assert found == {k: t.type_name for k, t in TOPICS.items()}


# -- the repository stands on its own (a clone has nothing beside it) -------------------------
ROOT = Path(__file__).resolve().parents[2]
# the material a clone does not have: the team's reference notes and the paper's text file
OUTSIDE_NAMES = re.compile(r'shared/(paper|reference|hooks)|model-notes|ros-notes|'
                           r'trb-spectral-analysis-fds\.txt|/work/|/root/')
RELATIVE_PATH = re.compile(r'(?<![\w./])((?:\.\./)+[\w./-]*)')
MD_LINK = re.compile(r'\]\(([^)#\s]+)(?:#[^)]*)?\)')


def _tracked_text_files():
    out = subprocess.run(['git', 'ls-files', '-z', '--cached', '--others', '--exclude-standard'],
                         cwd=ROOT, capture_output=True, check=True)
    for name in out.stdout.decode().split('\0'):
        path = ROOT / name
        if not name or not path.is_file() or path.suffix in {'.png', '.json'}:
            continue
        try:
            yield name, path.read_text()
        except UnicodeDecodeError:
            continue


def outside_references(name, text):
    """Return the places in one tracked file that name a path outside the repository."""
    here = (ROOT / name).parent
    bad = [f'{name}: {m.group(0)}' for m in OUTSIDE_NAMES.finditer(text)]
    for m in RELATIVE_PATH.finditer(text):
        target = (here / m.group(1)).resolve()
        if ROOT not in target.parents and target != ROOT:
            bad.append(f'{name}: {m.group(1)}')
    if name.endswith('.md'):
        for m in MD_LINK.finditer(text):
            link = m.group(1)
            if '://' in link or link.startswith('mailto:'):
                continue
            target = (here / link).resolve()
            if ROOT not in target.parents or not target.exists():
                bad.append(f'{name}: link {link}')
    return bad


def test_no_tracked_file_names_a_path_outside_the_repository():
    files = dict(_tracked_text_files())
    assert 'README.md' in files and 'docs/model.md' in files
    del files['test/process/test_docs.py']                   # names the patterns to find them
    bad = [b for name, text in files.items() for b in outside_references(name, text)]
    assert not bad, bad


def test_the_outside_path_check_can_fail():
    # the check above finds each kind of outside reference (so its silence means something)
    assert outside_references('README.md', 'see ../shared/reference/model-notes.md §2')
    assert outside_references('docs/model.md', 'in [notes](../../notes.md)')
    assert outside_references('docs/model.md', 'in [missing](nothing-here.md)')
    assert outside_references('trb_ros/model/_rail.py', '# ../../../elsewhere/x.md')
    assert not outside_references('config/fleets/line1_example.yaml', 'base: ../x.yaml')
    assert not outside_references('docs/node.md', 'see [the model](model.md)')


def test_license_is_the_apache_text_package_xml_names():
    text = (ROOT / 'LICENSE').read_text()
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text
    assert 'END OF TERMS AND CONDITIONS' in text
    assert '<license>Apache-2.0</license>' in (ROOT / 'package.xml').read_text()


def _tour_commands():
    """Give the shell commands of README's tour, in order (continuations joined)."""
    text = (ROOT / 'README.md').read_text()
    tour = text.split('## A five-minute tour')[1].split('\n## ')[0]
    blocks = re.findall(r'```sh\n(.*?)```', tour, re.S)
    return [line for b in blocks for line in b.replace('\\\n', ' ').splitlines() if line]


@pytest.mark.slow
def test_the_readme_tour_runs_as_written_in_a_fresh_directory(tmp_path, ros):
    # issue 33: README's `trb-review trb_recordings/*.mcap` found no file after README's node
    # command (the node records into trb_recordings/trb_spectra/); each command of the tour,
    # in order, as a user types it, from a fresh directory holding what they name; the
    # long-running ones (node, fleet) run until they recorded, then get Ctrl-C
    import os
    import shlex
    import shutil
    import signal
    import time
    bin_dir = Path(sys.executable).parent
    shutil.copytree(ROOT / 'config', tmp_path / 'config')
    shutil.copytree(ROOT / 'test' / 'data', tmp_path / 'test' / 'data')
    commands = _tour_commands()
    assert [shlex.split(c)[0].removeprefix('.venv/bin/') for c in commands] == [
        'trb_spectra_node', 'trb-publish', 'trb_spectra_fleet', 'trb-spectra', 'trb-review',
        'trb-replay', 'trb-sweep', 'trb-identify', 'trb_spectra_fleet', 'trb-foxglove']
    env = dict(os.environ)

    def argv(command):
        args = shlex.split(command)
        return [str(bin_dir / args[0].removeprefix('.venv/bin/')), *args[1:]]

    def recorded(directory, n=1):
        return len(list((tmp_path / 'trb_recordings').glob(f'{directory}/*.mcap'))) >= n

    def until(predicate, timeout=120):
        end = time.monotonic() + timeout
        while not predicate() and time.monotonic() < end:
            time.sleep(0.2)
        return predicate()
    from diagnostic_msgs.msg import DiagnosticArray
    from trb_ros.ros.interface import LATCHED
    probe = ros.node('tour')
    seen = {}
    for ns in ('', '/line1/bridge_017', '/line1/bridge_018', '/line1/bridge_019'):
        probe.create_subscription(DiagnosticArray, f'{ns}/trb_spectra/bands',
                                  lambda m, ns=ns: seen.setdefault(ns, []).append(m),
                                  LATCHED.profile())

    def speed_of(m):
        return float({kv.key: kv.value for kv in m.status[0].values}['speed_mps'])
    node = subprocess.Popen(argv(commands[0]), cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert ros.spin_until(lambda: seen.get('') and recorded('trb_spectra'), 120)
        r = subprocess.Popen(argv(commands[1]), cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        assert ros.spin_until(lambda: r.poll() is not None, 60)
        out, err = r.communicate()
        assert r.returncode == 0 and 'sent speed 19.5 m/s on /speed' in out, err
        assert ros.spin_until(lambda: speed_of(seen[''][-1]) == 19.5, 60)   # it answered
    finally:
        node.send_signal(signal.SIGINT)
        out, _ = node.communicate(timeout=60)
    assert node.returncode == 0 and 'Traceback' not in out, out[-2000:]
    fleet = subprocess.Popen(argv(commands[2]), cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        assert ros.spin_until(lambda: all(seen.get(f'/line1/bridge_0{i}') for i in
                                          (17, 18, 19)), 120)
        assert until(lambda: all(recorded(f'bridge_0{i}') for i in (17, 18, 19)))
    finally:
        fleet.send_signal(signal.SIGINT)
        out, _ = fleet.communicate(timeout=60)
    assert fleet.returncode == 0 and 'Traceback' not in out, out[-2000:]
    for command in commands[3:8]:
        if 'trb-sweep' in command:
            continue                  # test_sweep_cli.py runs README's study as written
        command = command.replace('<file>.mcap', next(
            (tmp_path / 'trb_recordings' / 'trb_spectra').glob('*.mcap')).name)
        r = subprocess.run(argv(command), cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, (command, r.stdout[-1000:], r.stderr[-1000:])
        assert 'Traceback' not in r.stderr, command
        if 'trb-review' in command:
            assert r.stdout.count('-> agreement') == 4, r.stdout[-2000:]   # node + 3 sections
    assert (tmp_path / 'out' / 'review_trb_spectra.png').is_file()
    # see it live: the line's fleet, then the bridge (on a free port: another run on this
    # machine may hold 8765), and a Foxglove client sees the three spans at their chainages
    from foxglove_client import FoxgloveClient
    fleet = subprocess.Popen(argv(commands[8]), cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    bridge = subprocess.Popen(argv(commands[9]) + ['--port', '0'], cwd=tmp_path, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = bridge.stdout.readline()
        assert line.startswith('trb-foxglove: serving ws://127.0.0.1:'), line
        client = FoxgloveClient(int(line.split('ws://127.0.0.1:')[1].split()[0]))
        client.wait_for(lambda: '/trb_foxglove/line' in client.channels, 120)
        client.subscribe('/trb_foxglove/line')

        def spans():
            scenes = client.messages('/trb_foxglove/line')
            return scenes and sorted(round(e.cubes[0].pose.position.x) for e in
                                     scenes[-1].entities if e.id.startswith('section:'))
        assert client.wait_for(lambda: spans() == [12015, 12055, 12092], 120), spans()
        client.close()
    finally:
        for p in (bridge, fleet):
            p.send_signal(signal.SIGINT)
        out_b, err_b = bridge.communicate(timeout=60)
        out_f, _ = fleet.communicate(timeout=60)
    assert bridge.returncode == 0 and 'Traceback' not in err_b, err_b[-2000:]
    assert fleet.returncode == 0 and 'Traceback' not in out_f, out_f[-2000:]


def test_every_repository_path_the_docs_name_exists():
    # issue 33: docs/fleet.md named trb_ros/sections.py (it is trb_ros/ros/sections.py)
    pattern = re.compile(r'(?<![\w/.<-])((?:trb_ros|config|test|docs|benchmarks)/'
                         r'[\w./-]*\.(?:py|yaml|md|csv|json|png))')
    missing = []
    for page in [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]:
        for path in pattern.findall(page.read_text()):
            if not (ROOT / path).exists() and not (page.parent / path).exists():
                missing.append(f'{page.relative_to(ROOT)}: {path}')
    assert not missing, '\n'.join(missing)
