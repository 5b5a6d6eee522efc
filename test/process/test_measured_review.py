"""The measurement loop live, then its recording through trb-review and trb-identify."""
import json
import subprocess
import sys

from builtin_interfaces.msg import Time
import pytest
from test_measured_node import DECLARED_K0, K0, MeasuringProbe, noisy, TRUTH_K0
from trb_ros.live.stamps import stamp_text
from trb_ros.recording.mcap import read_messages
from trb_ros.ros import messages as conv
from trb_ros.testing import start_node


@pytest.mark.slow
def test_fe_passages_give_the_pad_estimate_within_5_percent_and_warn_35_percent_softer(
        ros, tmp_path):
    node = start_node(ros, tmp_path / 'rec', **{K0: DECLARED_K0})
    probe = MeasuringProbe(ros)
    probe.wait_connected()
    passages = noisy(seed=22)
    for i, p in enumerate(passages):
        probe.send(p, 1_800_000_000 + 60 * i)
    # the estimate and then its residual (published after it, same stamp: the residual
    # had not come yet once in CI when the estimate had)
    assert ros.spin_until(lambda: probe.estimates and
                          probe.estimate()['passages'] == len(passages) and probe.residuals
                          and probe.residuals[-1].header.stamp ==
                          probe.estimates[-1].header.stamp, 60)
    e = probe.estimate()
    assert abs(e[K0] / TRUTH_K0 - 1) < 0.05, e
    assert e[f'{K0}.ci90_low'] < e[K0] < e[f'{K0}.ci90_high']
    assert e[f'{K0}.identifiable'] == 'true'
    assert e['level'] == 'WARN', e['message']             # |0.65 - 1| = 0.35: warn 0.2, error 0.5
    assert abs(e['drift_ratio'] - 0.35) < 0.05
    # issue 33: the line leads with K0 (the datasheet stiffness), K(f*) beside it, both named
    assert e['message'].startswith(f'pad K0 at 20 degC {e[K0] / 1e6:.4g} kN/mm (90 %: ')
    assert f'stiffness at the identified frequency {e["identified_frequency_hz"]:.0f} Hz' in \
        e['message']
    assert e['passage_ids'].count(',') == 2 and e['better_model'] in ('CS', 'FDS')
    # the stamp of the passage that caused it, and the residual of that passage
    assert probe.estimates[-1].header.stamp.sec == 1_800_000_120
    res = {s.name: conv.status_values(s) for s in probe.residuals[-1].status}
    assert set(res) == {f'trb_spectra/residual/{c}' for c in ('wheelset', 'rail', 'bridge')}
    ws = res['trb_spectra/residual/wheelset']
    assert len(ws['band_hz'].split(',')) == len(ws['measured_db'].split(',')) == 22
    assert float(ws['residual_rms_fitted_db']) < 2.0
    # the declared pads stay as they were (identify.apply is false)
    assert node.get_parameter(K0).value == DECLARED_K0
    node.finish()
    recorded = {}
    for f in sorted((tmp_path / 'rec').glob('*.mcap')):
        for m in read_messages(f).messages:
            recorded[m.topic] = recorded.get(m.topic, 0) + 1
    assert recorded.get('/measured_vibration') == 3
    assert recorded.get('/trb_spectra/pad_estimate', 0) >= 1
    assert recorded.get('/trb_spectra/residual', 0) >= 1

    # trb-review: the trend and the measured against predicted third octaves, PNG and CSV
    files = [str(f) for f in sorted((tmp_path / 'rec').glob('*.mcap'))]
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.review', *files, '--pads',
                        str(tmp_path / 'pads')], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert 'pad estimates: ' in r.stdout and 'WARN: pad K0 ' in r.stdout
    import csv
    with open(tmp_path / 'pads' / 'pad_estimates.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == recorded['/trb_spectra/pad_estimate']
    assert float(rows[-1][K0]) == pytest.approx(e[K0], rel=1e-12)
    assert float(rows[-1][f'{K0}.declared']) == DECLARED_K0
    assert rows[-1]['stamp'] == '1800000120.000000000'
    with open(tmp_path / 'pads' / 'residuals.csv') as fh:
        res_rows = list(csv.DictReader(fh))
    assert {r['component'] for r in res_rows} == {'wheelset', 'rail', 'bridge'}
    # a PNG per passage with a residual record (~/residual is the newest passage of a fit: a
    # passage superseded while a fit ran is in the later fits, not in a residual of its own)
    with_residual = {r['passage'] for r in res_rows}
    assert '1800000120.000000000' in with_residual
    pngs = sorted(p.name for p in (tmp_path / 'pads').glob('*.png'))
    import datetime as dt

    def named(p):                       # issue 33: by the passage's clock time (UTC), then id
        utc = dt.datetime.fromtimestamp(float(p), tz=dt.timezone.utc)
        return f'residual_{utc:%Y%m%dT%H%M%S}_{p}.png'
    assert pngs == sorted(['pad_trend.png', *(named(p) for p in with_residual)])
    from PIL import Image
    title = Image.open(tmp_path / 'pads' / 'pad_trend.png').text['Title']
    assert title.startswith('/trb_spectra: pads K0 38.46 kN/mm, slope 0.1306, span 30 m')

    # trb-identify on the same passages and the same declared case gives the node's numbers
    csv_path, params = tmp_path / 'passages.csv', tmp_path / 'case.yaml'
    rows = ['passage,speed_mps,component,band_hz,level_db']
    for i, p in enumerate(passages):
        pid = stamp_text(Time(sec=1_800_000_000 + 60 * i))
        rows += [f'{pid},{p.speed_mps!r},{s.component},{b:g},{lv!r}'
                 for s in p.spectra for b, lv in zip(s.band_hz, s.level_db)]
    csv_path.write_text('\n'.join(rows) + '\n')
    params.write_text(f'trb_spectra:\n  ros__parameters:\n    fastener:\n'
                      f'      stiffness_n_per_m: {DECLARED_K0!r}\n')
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.identify', '--params', str(params),
                        '--measured', str(csv_path), '--json', str(tmp_path / 'e.json')],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / 'e.json').read_text())
    assert d['estimate'][K0] == pytest.approx(e[K0], rel=1e-6)
    assert d['stiffness_at_identified_n_per_m'] == pytest.approx(
        e['stiffness_at_identified_n_per_m'], rel=1e-6)
    assert d['residual_rms_db']['fitted'] == pytest.approx(e['residual_rms_fitted_db'], rel=1e-6)


@pytest.mark.slow
def test_pads_through_the_seasons_live_compensated_then_reviewed(ros, tmp_path):
    # issue 34 live: pad_temperature steps, then FE-made passages at those temperatures
    # (test/data/fe_passages/seasons_*.csv, the FE reference's pads at each temperature):
    # healthy pads on a -10 degC morning and worn ones (0.7 K0) on a 40 degC afternoon,
    # the passages carrying no temperature (the node takes its own); then healthy pads whose
    # passages carry temperature_c = -5 while the node still reads 40 degC
    import dataclasses
    import numpy as np
    from fe_data import DATA, measured
    from sensor_msgs.msg import Temperature
    from trb_ros.measurement import read_passages_csv
    from trb_ros.ros.interface import TOPICS
    node = start_node(ros, tmp_path / 'rec')
    probe = MeasuringProbe(ros)
    temp = probe.n.create_publisher(Temperature, 'pad_temperature',
                                    TOPICS['pad_temperature'].qos.profile())
    probe.wait_connected()
    assert ros.spin_until(lambda: temp.get_subscription_count() > 0, 30)
    rng, sec = np.random.default_rng(2026), [1_800_000_000]
    declared = node.get_parameter(K0).value

    def year(name):
        return read_passages_csv(DATA / name)

    def send_at(name, t, *, own_temperature=None, set_temperature=True):
        if set_temperature:
            temp.publish(conv.temperature_message(t, Time(sec=sec[0])))
            assert ros.spin_until(lambda: node.get_parameter('fastener.temperature_c').value
                                  == t, 30)
        day = [p for p in year(name) if p.temperature_c == t]
        for i in range(5):
            sec[0] += 60
            p = measured([day[i % len(day)]], rng=rng)[0]
            probe.send(dataclasses.replace(p, temperature_c=own_temperature), sec[0])
        assert ros.spin_until(lambda: node.identify_idle and probe.estimates and
                              probe.estimates[-1].header.stamp.sec == sec[0], 120)
        return probe.estimate()

    cold = send_at('seasons_k0_40.csv', -10.0)
    assert abs(cold[K0] / declared - 1) < 0.05 and cold['level'] == 'OK', cold['message']
    assert cold['temperature_c'] == -10.0 and cold['reference_temperature_c'] == 20.0
    assert cold['stiffness_at_temperature_n_per_m'] > 1.8 * cold['stiffness_at_identified_n_per_m']
    assert "at the newest passage's -10 degC" in cold['message']
    hot = send_at('seasons_k0_28.csv', 40.0)
    assert abs(hot[K0] / (0.7 * declared) - 1) < 0.05 and hot['level'] == 'WARN', hot['message']
    assert (hot['temperature_min_c'], hot['temperature_max_c']) == (40.0, 40.0)
    own = send_at('seasons_k0_40.csv', -5.0, own_temperature=-5.0, set_temperature=False)
    assert node.get_parameter('fastener.temperature_c').value == 40.0
    assert abs(own[K0] / declared - 1) < 0.05 and own['level'] == 'OK', own['message']
    assert own['passage_temperature_c'] == '-5,-5,-5,-5,-5'
    node.finish()
    files = [str(f) for f in sorted((tmp_path / 'rec').glob('*.mcap'))]
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.review', *files, '--pads',
                        str(tmp_path / 'pads')], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    import csv
    with open(tmp_path / 'pads' / 'pad_estimates.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r['temperature_c']) for r in rows][-1] == -5.0
    assert {float(r['temperature_c']) for r in rows} >= {-10.0, 40.0, -5.0}
    assert all(float(r['reference_temperature_c']) == 20.0 for r in rows)
    from PIL import Image
    png = Image.open(tmp_path / 'pads' / 'pad_trend.png')
    assert png.size == (900, 1040)      # four panels of 2.6 in at 100 dpi: the temperature's too
