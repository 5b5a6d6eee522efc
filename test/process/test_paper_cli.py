"""trb-paper-figures as a user runs it (a child process)."""
import struct
import subprocess
import sys

import pytest
from test_paper import CALIBRATED, ROOT


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    return struct.unpack('>II', data[16:24])


@pytest.mark.slow
def test_paper_figures_command(tmp_path):
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.paper_figures', '--params',
                        str(CALIBRATED), '--out', str(tmp_path)], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in tmp_path.glob('*.png'))
    assert names == ['fig3_car_body.png', 'fig4_bogie.png', 'fig5_wheelset.png',
                     'fig6_rail.png', 'fig7_bridge.png']
    for n in names:
        w, h = _png_size(tmp_path / n)
        assert (w, h) == (800, 420)


def test_paper_figures_bad_file_one_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('trb_spectra:\n  ros__parameters:\n    fastener:\n      loss_factor: 7.0\n')
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.paper_figures', '--params',
                        str(bad), '--out', str(tmp_path)], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and 'fastener.loss_factor' in r.stderr


@pytest.mark.slow
def test_the_paper_page_table_is_the_commands_output():
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.paper_figures', '--table'],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() in (ROOT / 'docs' / 'paper.md').read_text()
