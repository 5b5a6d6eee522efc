"""
Hostile parameter files and --set values for trb-spectra (issue 9).

Each ends in one line and exit status 2 within 10 s, under a 4 GB memory limit.
"""
import subprocess
import sys
import textwrap
import time

import pytest

# the child limits its own address space to 4 GB, then runs trb-spectra
RUNNER = textwrap.dedent("""
    import resource, sys
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    from trb_ros.cli.spectra import main
    sys.exit(main(sys.argv[1:]))
""")


def _file(tmp_path, body):
    f = tmp_path / 'case.yaml'
    f.write_text('trb_spectra:\n  ros__parameters:\n' + textwrap.indent(body, '    '))
    return f


BOMB = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n' + ''.join(
    f'{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},'
    f'*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},'
    f'*{chr(97 + i)}]\n' for i in range(9))


@pytest.mark.parametrize('name, body, args, expect', [
    ('alias bomb', BOMB, [], 'YAML aliases'),
    ('deep nesting', 'x: ' + '[' * 5000 + ']' * 5000 + '\n', [], 'nested deeper'),
    ('recursive anchor', 'x: &a [*a]\n', [], 'trb-spectra: error'),
    ('400-digit integer', 'fastener:\n  stiffness_n_per_m: ' + '9' * 400 + '\n', [],
     'beyond double range'),
    ('5000-digit integer', 'fastener:\n  stiffness_n_per_m: ' + '9' * 5000 + '\n', [],
     'trb-spectra: error'),
    ('tiny spacing', 'fastener:\n  spacing_m: 1.0e-3\n', [], 'fastener.spacing_m'),
    ('huge span', 'bridge:\n  span_m: 1.0e+6\n', [], 'bridge.span_m'),
    ('tiny df', 'analysis:\n  df_hz: 1.0e-4\n', [], 'analysis.df_hz'),
    ('f_max 2000', 'analysis:\n  f_max_hz: 2000.0\n  band_edges_hz: [1.0, 10.0, 60.0, 2000.0]\n',
     [], 'analysis.f_max_hz'),
    ('deep --set value', 'speed_mps: 20.0\n', ['--set', 'speed_mps=' + '[' * 3000 + ']' * 3000],
     'trb-spectra: error'),
    ('huge file', 'x: "' + 'y' * (2 << 20) + '"\n', [], 'at most'),
])
def test_hostile_files_end_in_one_line(tmp_path, name, body, args, expect):
    f = _file(tmp_path, body)
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, '-c', RUNNER, '--params', str(f), *args],
                       capture_output=True, text=True, timeout=60)
    took = time.monotonic() - t0
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (name, r.returncode, r.stderr[-2000:])
    assert len(lines) == 1 and lines[0].startswith('trb-spectra: error: '), r.stderr[-2000:]
    assert expect in lines[0] and 'Traceback' not in r.stderr
    assert len(lines[0]) < 400
    assert took < 10.0, (name, took)
    assert r.stdout == ''
