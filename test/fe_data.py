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
        out.append(Passage(passage_id=p.passage_id, speed_mps=p.speed_mps, spectra=spectra,
                           temperature_c=p.temperature_c))
    return out


def raw_record(spectrum, *, fs, seconds, t0, rng):
    """
    Give (t, z) of a raw vertical acceleration whose third octaves are ``spectrum``'s levels.

    A multisine: in every band of ``spectrum`` (a MeasuredSpectrum, dB re 1e-6 m/s^2) that
    ``fs`` and ``seconds`` resolve, one tone on every frequency bin of the record whose
    neighbours lie inside the band too, with random phases and equal shares of the band's
    mean square: the Hann-windowed periodogram puts each band's power back in its own band.
    Content stays below fs / 2.56 (an anti-aliased sensor); gravity is on z.
    """
    from trb_ros.model import ThirdOctaveBands
    n = int(round(fs * seconds))
    t = np.arange(n) / fs
    df = fs / n
    bands = ThirdOctaveBands.within(1.0, 200.0)
    edges = dict(zip(bands.nominal_hz, zip(bands.lower_hz, bands.upper_hz)))
    z = np.full(n, 9.81)
    for band, level in zip(spectrum.band_hz, spectrum.level_db):
        lo, hi = edges[band]
        if hi * 2.56 > fs:
            continue
        bins = [k for k in range(1, n // 2) if (k - 1.5) * df >= lo and (k + 1.5) * df <= hi]
        if not bins:
            continue
        ms = (1e-6 * 10 ** (level / 20)) ** 2 / len(bins)
        for k in bins:
            z += np.sqrt(2 * ms) * np.cos(2 * np.pi * k * df * t + 2 * np.pi * rng.random())
    return t0 + t, z
