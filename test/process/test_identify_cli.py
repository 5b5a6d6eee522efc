"""trb-identify as a user runs it (a child process): its outputs and its one-line refusals."""
import re

from fe_data import fe_passages, measured
import numpy as np
import pytest
from test_measurement import CONFIG, K0, ROOT, SLOPE, truth_at
from trb_ros.measurement import identify_pads, read_passages_csv
from trb_ros.model import TRBParameters


@pytest.fixture(scope='module')
def model():
    """Give one sweep model of the default case for the library's fit beside the CLI's."""
    from trb_ros.model import TRBModel
    m = TRBModel(pad_solver='sweep')
    m.compute(TRBParameters())
    return m


def trb_identify(*args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, '-m', 'trb_ros.cli.identify', *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)


def noisy_csv(path, k0, slope, seed):
    """Write the FE passages of a pad state, offset +4 dB, seeded 1 dB noise, as a CSV."""
    rng = np.random.default_rng(seed)
    rows = ['passage,speed_mps,component,band_hz,level_db']
    for p in measured(fe_passages(k0, slope), rng=rng):
        for s in p.spectra:
            rows += [f'{p.passage_id},{p.speed_mps!r},{s.component},{b:g},{lv!r}'
                     for b, lv in zip(s.band_hz, s.level_db)]
    path.write_text('\n'.join(rows) + '\n')
    return read_passages_csv(path)


def _csv_of(path, rows):
    path.write_text('passage,speed_mps,component,band_hz,level_db\n'
                    + '\n'.join(','.join(map(str, r)) for r in rows) + '\n')
    return path


@pytest.mark.slow
def test_trb_identify_writes_the_json_the_issue_specifies_with_the_fits_numbers(tmp_path,
                                                                                model):
    csv_path, out = tmp_path / 'passages.csv', tmp_path / 'estimate.json'
    passages = noisy_csv(csv_path, 2.5e7, 0.2, seed=24)
    r = trb_identify('--params', str(CONFIG), '--measured', str(csv_path), '--fit',
                     f'{K0},{SLOPE}', '--json', str(out), '--plot', str(tmp_path / 'png'))
    assert r.returncode == 0, r.stderr
    import json
    d = json.loads(out.read_text())
    assert set(d) >= {'estimate', 'ci90', 'identifiable', 'identified_frequency_hz',
                      'stiffness_at_identified_n_per_m', 'stiffness_at_identified_ci90',
                      'excitation_offset_db', 'residual_rms_db', 'passages', 'bands',
                      'evaluations'}
    assert set(d['estimate']) == set(d['ci90']) == set(d['identifiable']) == {K0, SLOPE}
    assert set(d['residual_rms_db']) == {'declared', 'fitted', 'CS', 'FDS'}
    assert set(d['excitation_offset_db']) == {'60kmh', '70kmh', '80kmh'}
    assert (d['passages'], d['bands']) == (3, 22)
    # the same fit as the library's (another model and solver: equal to the fit's tolerance)
    e = identify_pads(TRBParameters(), passages, fit=(K0, SLOPE), model=model)
    assert d['estimate'][K0] == pytest.approx(e.estimate[K0], rel=1e-4)
    assert d['stiffness_at_identified_n_per_m'] == pytest.approx(
        e.stiffness_at_identified_n_per_m, rel=1e-5)
    truth = truth_at(2.5e7, 0.2, d['identified_frequency_hz'])
    lo, hi = d['stiffness_at_identified_ci90']
    assert abs(d['stiffness_at_identified_n_per_m'] / truth - 1) < 0.05
    assert sorted(p.name for p in (tmp_path / 'png').iterdir()) == [
        'passage_60kmh.png', 'passage_70kmh.png', 'passage_80kmh.png']
    assert lo < hi


@pytest.mark.slow
def test_trb_identify_prints_a_table_and_refuses_bad_input_in_one_line(tmp_path):
    csv_path = tmp_path / 'passages.csv'
    noisy_csv(csv_path, 4.0e7, 0.1306, seed=1)
    r = trb_identify('--params', str(CONFIG), '--measured', str(csv_path))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[1].startswith(f'{K0:<28}')
    assert 'FDS explains the data better' in r.stdout
    for args, message in [
        (['--fit', 'bridge.span_m'], "fit parameter 'bridge.span_m' is not fittable; allowed: "),
        (['--measured', str(tmp_path / 'none.csv')], 'none.csv: no such passages file'),
    ]:
        argv = ['--params', str(CONFIG), '--measured', str(csv_path), *args]
        r = trb_identify(*argv)
        assert r.returncode == 2 and 'Traceback' not in r.stderr
        assert r.stderr.count('\n') == 1 and message in r.stderr, r.stderr


@pytest.mark.slow
def test_trb_identify_is_bounded_and_hostile_files_are_one_line(tmp_path):
    # issue 32: a field over 131,072 characters and a level of 1e308 ended in tracebacks; a
    # 1 MB file of 13,000 passages needed over 3 GB and named an option it did not have
    bands = (50, 63, 80, 100)
    huge_field = _csv_of(tmp_path / 'field.csv', [('x' * 200_000, 20, 'wheelset', 50, 90)])
    huge_level = _csv_of(tmp_path / 'level.csv',
                         [('a', 20, 'wheelset', b, 1e308 if b == 63 else 90) for b in bands])
    many = _csv_of(tmp_path / 'many.csv', [(f'p{i}', 10 + (i % 100) / 10, 'wheelset', b, 90)
                                           for i in range(1000) for b in bands])
    for path, args, message in [
            (huge_field, (), 'field larger than field limit'),
            (huge_level, (), 'level_db[1] = 1e+308; allowed: [-300, 300]'),
            (many, ('--max-memory-bytes', str(300 * 2 ** 20)),
             r'passages = 1000: passages need about \d+ MB .*; allowed: at most \d+ passages '
             r'within --max-memory-bytes = 315 MB')]:
        r = trb_identify('--params', str(CONFIG), '--measured', str(path), *args)
        assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
        assert r.stderr.count('\n') == 1, r.stderr
        assert message in r.stderr or re.search(message, r.stderr), r.stderr


def test_readmes_identify_example_says_what_it_prints(tmp_path):
    # issue 33: README's example gave a 90 % interval that leaves out its file's true
    # 25 kN/mm with no word of why; the text now says so, and this holds it to the command
    import shlex
    text = (ROOT / 'README.md').read_text()
    cmd = re.search(r'```sh\n(\.venv/bin/trb-identify .*?)\n```', text, re.S).group(1)
    args = shlex.split(cmd.replace('\\\n', ' '))[1:]
    out = tmp_path / 'e.json'
    r = trb_identify(*args, '--json', str(out))
    assert r.returncode == 0, r.stderr
    import json
    e = json.loads(out.read_text())
    k = 'fastener.stiffness_n_per_m'
    lo, hi = e['ci90'][k]
    said = re.search(r'finds K0 = ([\d.]+) kN/mm and slope ([\d.]+); its 90 % interval '
                     r'\(([\d.]+)-([\d.]+) kN/mm\) leaves the\s+truth just outside', text)
    assert said, 'README no longer says what the example prints'
    assert f'{e["estimate"][k] / 1e6:.2f}' == said.group(1)
    assert f'{e["estimate"]["fastener.slope"]:.4f}' == said.group(2)
    assert (f'{lo / 1e6:.2f}', f'{hi / 1e6:.2f}') == said.group(3, 4)
    assert not lo <= 2.5e7 <= hi and abs(e['estimate'][k] / 2.5e7 - 1) < 0.005


def test_trb_identify_reads_each_passages_temperature_and_gives_k0_at_the_reference(tmp_path):
    # issue 34: the FE reference's healthy pads at -10, 15 and 40 degC (seasons_k0_40.csv),
    # the column temperature_c per passage: K0 at 20 degC as declared, and K at each
    # passage's temperature in the JSON
    import json
    from fe_data import DATA
    rows = (DATA / 'seasons_k0_40.csv').read_text().splitlines()
    keep = [rows[0]] + [r for r in rows[1:] if r.split(',')[2] in ('-10', '15', '40')
                        and r.split(',')[3] in ('wheelset', 'rail', 'bridge')]
    path = tmp_path / 'year.csv'
    path.write_text('\n'.join(keep) + '\n')
    r = trb_identify('--params', str(CONFIG), '--measured', str(path), '--json',
                     str(tmp_path / 'e.json'))
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / 'e.json').read_text())
    assert abs(d['estimate'][K0] / 4.0e7 - 1) < 0.02, d['estimate']    # noise-free FE levels
    assert d['reference_temperature_c'] == 20.0
    at = {a['passage']: a for a in d['at_temperature']}
    assert at['-10C_60kmh']['temperature_c'] == -10.0 and len(at) == 6
    # stiffer at -10 degC, softer at 40 degC: a_T^k of the default WLF (2.07 and 0.73, by hand
    # in test_temperature.py)
    k = d['stiffness_at_identified_n_per_m']
    assert at['-10C_60kmh']['stiffness_at_identified_n_per_m'] / k == pytest.approx(
        (10 ** (222 / 91.6)) ** 0.1306, rel=1e-6)
    assert at['40C_80kmh']['stiffness_at_identified_n_per_m'] / k == pytest.approx(
        (10 ** (-148 / 141.6)) ** 0.1306, rel=1e-6)
