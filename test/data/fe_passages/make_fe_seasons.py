"""
Make the passages of a year of pad temperatures with the independent finite-element reference.

Never with the model under test: the levels are the FDS third octaves of
:func:`trb_ros.reference.fe_spectra` (a direct FE harmonic analysis whose pad springs follow
the same WLF law, docs/verification.md) for the default case at the pad temperatures -10 to
40 degC in steps of 5 degC and two speeds (60 and 80 km/h), every component, the 22 bands
1.25-160 Hz.  Two pad states, one file each: healthy pads (K0 at 20 degC as declared,
40 kN/mm) ``seasons_k0_40.csv`` and pads worn to 0.7 of it (28 kN/mm)
``seasons_k0_28.csv``, in the columns trb-identify reads plus ``temperature_c``
(passage,speed_mps,temperature_c,component,band_hz,level_db).  Noise-free and without an
offset: the tests add seeded noise and the unknown excitation offset.

Run from the repository's root (about 8 minutes on one core):
``python test/data/fe_passages/make_fe_seasons.py``
"""
import csv
from pathlib import Path

from trb_ros.model import COMPONENTS, MODELS, TRBParameters
from trb_ros.reference import fe_spectra

HERE = Path(__file__).resolve().parent
DECLARED_N_PER_M = TRBParameters().fastener.stiffness_n_per_m
STATES = {'seasons_k0_40.csv': 1.0, 'seasons_k0_28.csv': 0.7}
TEMPERATURES_C = tuple(range(-10, 41, 5))
SPEEDS_KMH = (60, 80)


def main():
    """Write the two files."""
    for name, share in STATES.items():
        path = HERE / name
        with open(path, 'w', newline='') as fh:
            w = csv.writer(fh, lineterminator='\n')
            w.writerow(['passage', 'speed_mps', 'temperature_c', 'component', 'band_hz',
                        'level_db'])
            for temp in TEMPERATURES_C:
                for kmh in SPEEDS_KMH:
                    v = kmh / 3.6
                    p = TRBParameters().replace(**{
                        'fastener.stiffness_n_per_m': share * DECLARED_N_PER_M,
                        'fastener.temperature_c': float(temp), 'speed_mps': v})
                    t = fe_spectra(p).third_octave
                    m = MODELS.index('FDS')
                    for c, comp in enumerate(COMPONENTS):
                        for b, band in enumerate(t.nominal_hz):
                            w.writerow([f'{temp}C_{kmh}kmh', repr(v), f'{temp:g}', comp,
                                        f'{band:g}', f'{t.level_db[m, c, b]:.6f}'])
                    print(name, temp, kmh, flush=True)


if __name__ == '__main__':
    main()
