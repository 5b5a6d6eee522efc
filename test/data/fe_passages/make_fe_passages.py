"""
Make the measured-passage test data with the independent finite-element reference.

Never with the model under test: the levels are the FDS third octaves of
:func:`trb_ros.reference.fe_spectra` (a direct FE harmonic analysis, docs/verification.md)
for the default case at each pad state (K0 25, 40 and 70 kN/mm; slope 0.1306 and 0.2) and
three speeds (60, 70 and 80 km/h), every component, the 22 bands 1.25-160 Hz.  One file per
pad state, ``k0_<kN/mm>_slope_<k>.csv``, in the columns trb-identify reads
(passage,speed_mps,component,band_hz,level_db).  Noise-free and without an offset: the tests
add seeded noise and the unknown excitation offset.

Run from the repository's root (about 3 minutes):
``python test/data/fe_passages/make_fe_passages.py``
"""
import csv
from pathlib import Path

from trb_ros.model import COMPONENTS, MODELS, TRBParameters
from trb_ros.reference import fe_spectra

HERE = Path(__file__).resolve().parent
STIFFNESS_KN_PER_MM = (25, 40, 70)
SLOPES = (0.1306, 0.2)
SPEEDS_KMH = (60, 70, 80)


def main():
    """Write the six files."""
    for k0 in STIFFNESS_KN_PER_MM:
        for slope in SLOPES:
            path = HERE / f'k0_{k0}_slope_{slope}.csv'
            with open(path, 'w', newline='') as fh:
                w = csv.writer(fh, lineterminator='\n')
                w.writerow(['passage', 'speed_mps', 'component', 'band_hz', 'level_db'])
                for kmh in SPEEDS_KMH:
                    v = kmh / 3.6
                    p = TRBParameters().replace(**{'fastener.stiffness_n_per_m': k0 * 1e6,
                                                   'fastener.slope': slope, 'speed_mps': v})
                    t = fe_spectra(p).third_octave
                    m = MODELS.index('FDS')
                    for c, comp in enumerate(COMPONENTS):
                        for b, band in enumerate(t.nominal_hz):
                            w.writerow([f'{kmh}kmh', repr(v), comp, f'{band:g}',
                                        f'{t.level_db[m, c, b]:.6f}'])
            print(path.name)


if __name__ == '__main__':
    main()
