"""
The measured-passage test data made by the FE reference (test/data/fe_passages), as passages.

What the tests of issue 22 measure with: noise-free FE levels, or with seeded 1 dB noise and
an unknown +4 dB excitation offset.
"""
from pathlib import Path

import numpy as np
from trb_ros.measurement import MeasuredSpectrum, Passage, read_passages_csv

DATA = Path(__file__).parent / 'data' / 'fe_passages'
MEASURED = ('wheelset', 'rail', 'bridge')
OFFSET_DB, NOISE_DB = 4.0, 1.0


def fe_passages(k0, slope):
    return read_passages_csv(DATA / f'k0_{k0 / 1e6:.0f}_slope_{slope}.csv')


def measured(passages, components=MEASURED, rng=None, offset=OFFSET_DB, bands=None):
    """Give the passages' chosen components, offset, with seeded noise when ``rng`` is given."""
    out = []
    for p in passages:
        spectra = []
        for s in p.spectra:
            if s.component not in components:
                continue
            keep = [i for i, b in enumerate(s.band_hz) if bands is None or bands[0] <= b <=
                    bands[1]]
            lv = np.array(s.level_db)[keep] + offset
            if rng is not None:
                lv = lv + NOISE_DB * rng.standard_normal(lv.size)
            spectra.append(MeasuredSpectrum(component=s.component,
                                            band_hz=[s.band_hz[i] for i in keep], level_db=lv))
        out.append(Passage(passage_id=p.passage_id, speed_mps=p.speed_mps, spectra=spectra))
    return out
