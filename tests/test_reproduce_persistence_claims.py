"""The persistence claims (B1's change, the rate of change's peak, PD1 against P(F̄)) on
hand-made summaries with known answers, on the tiny reproduction and on the committed data."""

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from forcetopo.figures.sources import EnsembleEntry, FigureSources
from forcetopo.reproduce import claims as C

RHO = np.round(np.arange(0.62, 0.9 + 1e-9, 0.005), 10)
T = np.round(np.arange(0.0, 4.0 + 1e-9, 0.02), 10)
BINS = 40
COUNT = 16
MACHINE = Path(__file__).resolve().parents[1] / "data" / "reproduction" / "machine"
NEW = ("b1_change_075_080", "rate_of_change_peaks_near_jamming", "pd1_separates_friction")


def summary(*, b1_centre=0.775, rate_peak=0.80, tp1=10.0, pdf_shift=0.0, persistence=True,
            std=0.01):
    """A summary-like object. B1/N: a tanh step in ρ centred at ``b1_centre`` (its F̄ profile a
    bump at 1); the rates: a hump at ``rate_peak``; total persistence of PD1 ``tp1``; P(F̄)
    flat, shifted by ``pdf_shift``; every std ``std`` except the rates' (2 % of the hump)."""
    P = RHO.size
    step = 0.5 * (1 + np.tanh((RHO - b1_centre) / 0.01))
    mean = {"b1_per_n": 0.2 * step[:, None] * np.exp(-((T - 1.0) ** 2))[None, :],
            "pdf": np.full((P, BINS), 0.5 + pdf_shift), "z": 1 + 3 * step}
    if persistence:
        hump = 1.0 - 200 * (RHO - rate_peak) ** 2
        for key in C.RATE_KEYS:
            mean[key] = hump.copy()
            mean[key][0] = math.nan  # no snapshot before the first
        mean[C.PD1_KEY] = np.full(P, tp1)
    sd = {k: np.full_like(v, 0.02 if k in C.RATE_KEYS else std) for k, v in mean.items()}
    count = {k: np.full(v.shape, COUNT) for k, v in mean.items()}
    return SimpleNamespace(mean=mean, std=sd, count=count, rho_target=RHO, thresholds=T,
                           parameters={})


def entry(preset, s, rho_c_z=0.80):
    e = 0.002
    return EnsembleEntry(path=Path(f"systems/{preset}"), summary=s, label=preset, preset=preset,
                         n=1000, rp=0.2, mu=0.5, kt=3.9 if "static" in preset else 0.0,
                         vc=1e-4, static="static" in preset, sweep=None, snapshots=None,
                         rho_c={"b0": (0.79, 0.79 - e, 0.79 + e),
                                "z": (rho_c_z, rho_c_z - e, rho_c_z + e)})


def claims_of(static=None, kinetic=None, rho_c_z=0.80):
    static = static or {}
    kinetic = kinetic or {}
    entries = [entry(p, summary(**(static if "static" in p else kinetic)), rho_c_z)
               for p in ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static")]
    return {c.id: c for c in C.evaluate_claims(FigureSources(entries)) if c.id in NEW}


def test_the_new_claims_are_in_the_table():
    assert set(NEW) <= set(C.CLAIMS)


def test_agree_on_known_answers():
    claims = claims_of(static={"tp1": 12.0}, kinetic={"tp1": 10.0})
    for cid in NEW:
        assert claims[cid].verdict == "agree", (cid, claims[cid].reason)
    b1 = claims["b1_change_075_080"]
    assert b1.value == pytest.approx(0.775, abs=0.003)
    assert 0 < b1.error < 0.01
    rate = claims["rate_of_change_peaks_near_jamming"]
    assert all(r["rho_peak"] == pytest.approx(0.80) for r in rate.details.values())
    assert len(rate.details) == 8  # 4 systems x PD0, PD1
    sep = claims["pd1_separates_friction"]
    assert sep.value == pytest.approx(2.0)
    se = 0.01 / math.sqrt(COUNT)  # std / sqrt(count)
    assert sep.error == pytest.approx(math.hypot(se, se))
    assert "z = 565.7" in sep.reason


def test_disagree_on_known_answers():
    claims = claims_of(static={"b1_centre": 0.86, "pdf_shift": 0.2, "rate_peak": 0.95},
                       kinetic={"b1_centre": 0.86, "rate_peak": 0.95})
    # B1 changes at 0.86 (static and kinetic alike); the rates only grow (maximum at the
    # end); P(F̄) differs by 20 s.e. while PD1's total persistence is the same
    for cid in NEW:
        assert claims[cid].verdict == "disagree", (cid, claims[cid].reason)


def test_peak_far_from_jamming_disagrees_and_noise_is_not_yet():
    claims = claims_of(rho_c_z=0.70)
    assert claims["rate_of_change_peaks_near_jamming"].verdict == "disagree"
    # PD1 and P(F̄) both alike: nothing shown either way
    assert claims_of()["pd1_separates_friction"].verdict == "not yet"


def test_summaries_without_the_measures_are_not_yet():
    entries = [entry(p, summary(persistence=False))
               for p in ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static")]
    claims = {c.id: c for c in C.evaluate_claims(FigureSources(entries))}
    assert claims["b1_change_075_080"].verdict == "agree"  # B1 was always in the summaries
    for cid in NEW[1:]:
        assert claims[cid].verdict == "not tested"
        assert "not tested here (the summaries hold no" in claims[cid].reason


def test_on_the_tiny_reproduction(tiny_reproduction):
    claims = {c.id: c for c in C.evaluate_claims([tiny_reproduction])}
    for cid in NEW:
        c = claims[cid]
        assert c.verdict in ("agree", "disagree", "not yet")
        assert c.measured != "n/a" and "data missing" not in c.reason, (cid, c.reason)
        assert math.isfinite(c.value) and math.isfinite(c.error)


@pytest.mark.skipif(not MACHINE.is_dir(), reason="no exported machine data")
def test_on_the_committed_machine_data():
    """The committed export holds the persistence measures: every new claim has its number,
    its error and a verdict."""
    claims = {c.id: c for c in C.evaluate_claims([MACHINE])}
    for cid in NEW:
        c = claims[cid]
        assert c.verdict in ("agree", "disagree", "not yet")
        assert "data missing" not in c.reason and "hold no" not in c.reason, (cid, c.reason)
        assert math.isfinite(c.value) and math.isfinite(c.error)
