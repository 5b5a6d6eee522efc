"""trb-spectra and trb-bench as a user runs them: output, JSON format, plots, clean errors."""
import json
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from trb_ros.model import compute_spectra, TRBParameters

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'nanchang_metro.yaml'


def run(*args, tool='trb_ros.cli.spectra'):
    return subprocess.run([sys.executable, '-m', tool, *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)


@pytest.mark.slow
def test_band_table(tmp_path):
    r = run('--params', str(CONFIG))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith('TRB spectra: V = 22.222 m/s (80.0 km/h)')
    rows = [ln for ln in lines if ln.startswith(('CS ', 'FDS '))]
    assert len(rows) == 2 * 5 * 3 + 2 * 5             # bands, then VLz per model x component
    assert rows[0].split()[:3] == ['CS', 'car_body', 'low']
    assert rows[30].split()[:2] == ['CS', 'car_body']
    assert rows[30].endswith('not uncomfortable')     # a_w 0.019 m/s2 (ISO 2631-1 Annex C)
    from trb_ros.model import compute_spectra
    w = compute_spectra().weighted_figures('CS', 'wheelset')
    assert rows[32].split()[1:5] == ['wheelset', f'{w["vlz_max_db"]:.2f}', f'{w["vlz_db"]:.2f}',
                                     f'{w["wk_rms_m_s2"]:.4e}']


def test_json_format_and_values(tmp_path):
    out = tmp_path / 'out.json'
    r = run('--params', str(CONFIG), '--set', 'speed_mps=20.0', '--json', str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert set(d) == {'frequency_hz', 'spectra', 'bands', 'third_octave', 'weighted',
                      'bridge_frequencies_hz', 'parameters'}
    assert set(d['spectra']) == set(d['bands']) == {'CS', 'FDS'}
    comps = {'car_body', 'bogie', 'wheelset', 'rail', 'bridge'}
    assert set(d['spectra']['CS']) == comps
    b = d['bands']['FDS']['wheelset']['medium']
    assert set(b) == {'rms_m_s2', 'peak_m_s2', 'peak_hz', 'level_db'}
    assert d['parameters']['speed_mps'] == 20.0
    # the numbers are the model core's for the same inputs
    ref = compute_spectra(TRBParameters().replace(speed_mps=20.0))
    np.testing.assert_allclose(d['spectra']['FDS']['rail'], ref.spectrum('FDS', 'rail'))
    assert b['rms_m_s2'] == pytest.approx(ref.band('FDS', 'wheelset', 'medium')['rms_m_s2'])
    # band figures recomputed from the published spectra by the documented rule
    f = np.array(d['frequency_hz'])
    A = np.array(d['spectra']['FDS']['wheelset'])
    sel = (f >= 10) & (f <= 60)
    rms = np.sqrt(np.trapezoid(A[sel] ** 2 / (0.2308 * f[sel]), f[sel]))
    assert b['rms_m_s2'] == pytest.approx(rms, rel=1e-12)
    assert b['level_db'] == pytest.approx(20 * np.log10(rms / 1e-6))
    assert b['peak_m_s2'] == pytest.approx(A[sel].max())


@pytest.mark.parametrize('args, message', [
    (['--set', 'fastener.loss_factor=1.5'],
     'trb-spectra: error: fastener.loss_factor = 1.5 is out of range; allowed: [0, 1)'),
    (['--set', 'fastener.stifness_n_per_m=4e7'],
     "trb-spectra: error: unknown parameter 'fastener.stifness_n_per_m'; did you mean "
     "'fastener.stiffness_n_per_m'?"),
    (['--set', 'speed_mps=nan'],
     'trb-spectra: error: speed_mps = nan is not allowed; allowed: a finite number in '
     '(0, 150] m/s'),
    (['--params', '/no/such/file.yaml'],
     'trb-spectra: error: /no/such/file.yaml: no such parameter file'),
    (['--set', 'vehicle.tread=flat'],
     "trb-spectra: error: vehicle.tread = 'flat' is unknown; allowed: one of 'tapered', 'worn'"),
])
def test_bad_input_one_line_no_traceback_no_json(tmp_path, args, message):
    out = tmp_path / 'out.json'
    r = run(*args, '--json', str(out))
    assert r.returncode == 2
    assert r.stderr.strip() == message
    assert 'Traceback' not in r.stderr and r.stdout == ''
    assert not out.exists() and not list(tmp_path.iterdir())


def test_not_a_parameter_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('just: [a, list]\n')
    r = run('--params', str(bad))
    assert r.returncode == 2 and r.stderr.count('\n') == 1
    assert 'expected "<node>: ros__parameters: {...}"' in r.stderr


@pytest.mark.slow
def test_plots(tmp_path):
    # before: no case in any title, linear y axes, no FDS - CS panel, unweighted bars only and
    # a mostly white VLz table.  Every PNG now carries the case in its title (also its PNG
    # Title text record, read here); a case other than the default shows it is the case's
    r = run('--set', 'speed_mps=15', '--set', 'fastener.stiffness_n_per_m=3.0e+7',
            '--set', 'vehicle.coaches=2', '--plot', str(tmp_path / 'plots'))
    assert r.returncode == 0, r.stderr
    from matplotlib.image import imread
    from PIL import Image
    files = sorted(p.name for p in (tmp_path / 'plots').iterdir())
    comps = ('bogie', 'bridge', 'car_body', 'rail', 'wheelset')
    assert files == sorted(['band_levels.png', 'vlz.png'] + [f'spectrum_{c}.png' for c in comps]
                           + [f'third_octave_{c}.png' for c in comps])
    for name in files:
        path = tmp_path / 'plots' / name
        img = imread(path)
        assert img.shape[0] >= 400 and img.shape[1] >= 800, (name, img.shape)
        assert img[..., :3].std() > 0.05, name          # not a blank canvas
        with Image.open(path) as im:
            title = im.text['Title']
        for part in ('15.0 m/s (54 km/h)', 'K0 30 kN/mm', 'slope 0.1306',
                     'span 30 m', '2 coaches'):
            assert part in title, (name, title)


@pytest.mark.slow
def test_bench_json_last_line():
    # the benchmark runs and reports its five medians (no timing is asserted: a script, not a
    # timed test); a coarse grid keeps it short here
    r = run('--df', '1.0', '--f-min', '3.0', '--json', tool='benchmarks.bench')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    for k in ('fe_reference_s', 'cold_s', 'pad_update_s', 'speed_update_s', 'roughness_update_s'):
        assert d[k] > 0
    assert d['n_frequencies'] == 198                # 3, 4, ..., 200 Hz
    # the top level is the node's pad solver; both solvers are measured
    assert d['pad_solver'] == 'eigen' and set(d['solvers']) == {'eigen', 'sweep'}
    assert d['solvers']['eigen']['pad_solver_in_use'] == 'eigen'      # default pads mirror
    assert d['pad_update_s'] == d['solvers']['eigen']['pad_update_s']
    assert 'eigen' in r.stdout and 'sweep' in r.stdout
    # trains of 1, 3 and 6 coaches (issue 11)
    assert set(d['trains']) == {'1', '3', '6'}
    for t in d['trains'].values():
        assert t['pad_update_s'] > 0 and t['speed_update_s'] > 0 and t['cold_s'] > 0


@pytest.mark.slow
def test_demo_runs_and_exits_by_itself(tmp_path):
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.demo', '--duration', '11',
                        '--record-dir', str(tmp_path)],
                       capture_output=True, text=True, cwd=ROOT, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout
    assert 'V = 22.22 m/s  K0 = 4e+07 N/m' in out                # start-up: the default case
    assert 'V = 24.00 m/s' in out and 'K0 = 3e+07 N/m' in out     # ramp and softer pads
    assert 'k = 0.149' in out                                      # the fitted curve
    assert 'stopping the node.' in out
    assert f'recorded to {tmp_path}' in out


@pytest.mark.slow
def test_latency_benchmark_runs():
    r = run('-n', '20', '--json', tool='benchmarks.latency')
    assert r.returncode == 0, r.stderr[-2000:]
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert d['n'] == 20 and d['lost'] == 0
    assert 0 < d['end_to_end_p50_s'] <= d['end_to_end_p99_s']


def test_a_non_finite_result_never_reaches_the_json(tmp_path, monkeypatch, capsys):
    # a fault injected into the model: NaN in one spectrum; the tool says so in one line,
    # exit 2, and writes no JSON (which could not hold NaN anyway: allow_nan=False)
    import math

    from trb_ros.cli import spectra
    from trb_ros.model import TRBModel
    real = TRBModel.compute

    def poisoned(self, params):
        r = real(self, params)
        r.acceleration_m_s2[0, 2, 7] = math.nan
        return r
    monkeypatch.setattr(TRBModel, 'compute', poisoned)
    out = tmp_path / 'out.json'
    assert spectra.main(['--json', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('trb-spectra: error: non-finite spectra')
    assert 'CS/wheelset' in err[0] and not out.exists()


@pytest.mark.slow
def test_seasons_benchmark_script_runs():
    # the seasons measurement (a script; no figure asserted): one trial a state is one month,
    # so January or July (or both) is not drawn, and it says so (it was a format TypeError);
    # C1 is reported per temperature window
    r = run('--trials', '1', '--seeds', '1', '--json', tool='benchmarks.seasons_bench')
    assert r.returncode == 0 and 'Traceback' not in r.stderr, r.stderr[-2000:]
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert set(d['coverage']) == {'healthy', 'worn'}
    for row in d['coverage'].values():
        assert None in (row['uncompensated_jan'], row['uncompensated_jul']), row
    assert r.stdout.count('none drawn') >= 2, r.stdout
    assert d['c1']['-10..40']['passages'] == 22                 # 11 temperatures x 2 speeds


@pytest.mark.slow
def test_publish_benchmark_script_runs():
    # trb-publish with its profile and with Fast DDS's defaults (a script; no time asserted)
    r = run('--runs', '1', '--json', tool='benchmarks.publish_bench')
    assert r.returncode == 0 and 'Traceback' not in r.stderr, r.stderr[-2000:]
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert d['runs'] == 1 and d['with_profile_s']['median'] > 0
    assert d['fast_dds_defaults_s']['median'] > 0


@pytest.mark.slow
def test_record_rate_script_runs():
    # the data-rate measurement (a script; no rate is asserted here): a short run reports
    # MB/min and the messages per topic, with spectra fewer than bands (record.spectra_period_s)
    r = run('--duration', '4', '--timetable', '120,30,18', '--json',
            tool='benchmarks.record_rate')
    assert r.returncode == 0, r.stderr[-2000:]
    d = json.loads(r.stdout.strip().splitlines()[-1])
    t, idle, line = d['train'], d['no_train'], d['line']
    assert t['bytes'] > 0 and t['mb_per_min'] > 0 and t['speed_messages_sent'] >= 30
    m = t['messages']
    assert m['/trb_spectra/bands'] > m['/trb_spectra/spectra'] >= 1
    # no train (0 m/s, below input.min_speed_mps): the start-up result only, a slower growth
    assert idle['messages']['/trb_spectra/bands'] == 1 and idle['mb_per_min'] < t['mb_per_min']
    # the line: 18 h x 30/120 = 270 min a day with a train, the rest without
    assert line['train_min_per_day'] == pytest.approx(270.0)
    assert line['mb_per_day'] == pytest.approx(270 * t['mb_per_min'] + 1170 * idle['mb_per_min'])
    bad = run('--timetable', '10,20,5', tool='benchmarks.record_rate')
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "trb-record-rate: error: --timetable '10,20,5': expected HEADWAY_S,CROSSING_S,HOURS "
        'with 0 < CROSSING_S <= HEADWAY_S and HOURS in [0, 24]']
