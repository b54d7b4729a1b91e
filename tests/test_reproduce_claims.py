"""The claims table (forcetopo.reproduce.claims): verdict rules, curve readings, and every
claim on hand-made summaries with known answers, then on the tiny reproduction."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.figures.sources import EnsembleEntry, FigureSources
from forcetopo.reproduce import claims as C
from forcetopo.cli import claims as claims_cli

NAN = math.nan


# ----------------------------------------------------------------------------- rules


def test_difference_verdict():
    assert C.difference_verdict(1.0, 0.1, expect=+1) == "agree"
    assert C.difference_verdict(-1.0, 0.1, expect=+1) == "disagree"
    assert C.difference_verdict(0.1, 0.1, expect=+1) == "not yet"
    assert C.difference_verdict(-1.0, 0.1, expect=-1) == "agree"
    assert C.difference_verdict(NAN, 0.1, expect=+1) == "not yet"


def test_range_verdict():
    assert C.range_verdict([0.80, 0.82], [0.005, 0.005], 0.79, 0.83) == "agree"
    assert C.range_verdict([0.80, 0.832], [0.005, 0.005], 0.79, 0.83) == "agree"  # within 1 err
    assert C.range_verdict([0.80, 0.86], [0.005, 0.005], 0.79, 0.83) == "disagree"
    assert C.range_verdict([0.80, 0.838], [0.005, 0.005], 0.79, 0.83) == "not yet"
    assert C.range_verdict([0.80, NAN], [0.005, 0.005], 0.79, 0.83) == "not yet"
    assert C.range_verdict([], [], 0.79, 0.83) == "not yet"


def test_trend_verdict_decreasing_increasing_flat_nan():
    x = [0.0, 0.1, 0.2, 0.4, 0.5]
    dec = [0.83, 0.82, 0.81, 0.80, 0.79]
    err = [0.002] * 5
    verdict, slope, slope_err = C.trend_verdict(x, dec, err, expect=-1)
    assert verdict == "agree"
    assert slope == pytest.approx(np.polyfit(x, dec, 1)[0])  # equal weights: plain fit
    assert C.trend_verdict(x, dec[::-1], err, expect=-1)[0] == "disagree"
    assert C.trend_verdict(x, [0.80, 0.81, 0.80, 0.81, 0.80], [0.02] * 5, expect=-1)[0] == \
        "not yet"
    assert C.trend_verdict(x, [0.83, NAN, 0.81, 0.80, 0.79], err, expect=-1)[0] == "not yet"
    # decreasing overall but one significant step up: not monotonic
    assert C.trend_verdict(x, [0.83, 0.78, 0.82, 0.77, 0.76], err, expect=-1)[0] == "disagree"
    # unknown errors: the slope error comes from the residuals
    assert C.trend_verdict(x, dec, [NAN] * 5, expect=-1)[0] == "agree"


def test_half_height_width_and_peak_position():
    x = np.linspace(0, 4, 401)
    sigma = 0.3
    y = np.exp(-((x - 1.4) ** 2) / (2 * sigma ** 2))
    assert C.half_height_width(x, y) == pytest.approx(2 * math.sqrt(2 * math.log(2)) * sigma,
                                                      abs=0.011)
    box = np.where((x >= 1.0) & (x <= 2.5), 1.0, 0.1)
    assert C.half_height_width(x, box) == pytest.approx(1.5, abs=0.011)
    assert math.isnan(C.half_height_width(x, np.zeros_like(x)))
    pos, err = C.peak_position(x, y, np.full_like(x, 1e-6))
    assert pos == pytest.approx(1.4) and err == pytest.approx(0.005)
    # a noise of 0.5 of the peak makes it indistinguishable over about +-0.35
    pos, err = C.peak_position(x, y, np.full_like(x, 0.5))
    assert err == pytest.approx(sigma * math.sqrt(2 * math.log(2)), abs=0.02)


def test_interior_extremum():
    x = np.linspace(0.6, 0.9, 31)
    hump = 10 - 400 * (x - 0.8) ** 2
    se = np.full_like(x, 0.1)
    verdict, xk, rise, fall = C.interior_extremum(x, hump, se, kind="max")
    assert verdict == "agree" and xk == pytest.approx(0.8)
    assert rise == pytest.approx(400 * 0.2 ** 2) and fall == pytest.approx(400 * 0.1 ** 2)
    assert C.interior_extremum(x, x, se, kind="max")[0] == "disagree"
    assert C.interior_extremum(x, 10 - 400 * (x - 0.88) ** 2, np.full_like(x, 0.5),
                               kind="max")[0] == "not yet"  # the fall is 0.16: noise
    assert C.interior_extremum(x, -hump, se, kind="min")[0] == "agree"


# ----------------------------------------------------------------------------- hand-made data

RHO = np.round(np.arange(0.62, 0.9 + 1e-9, 0.005), 10)
T = np.round(np.arange(0.0, 4.0 + 1e-9, 0.02), 10)
R_EDGES = np.round(np.arange(0.0, 3.0 + 1e-9, 0.02), 10)
COUNT = 16


def summary(*, b0_per_n=None, z=None, gr=None, b0_per_np=None, mcs=None, n=1000,
            std=0.01, b0_at_fm=None):
    """A summary-like object: each given quantity with std ``std`` and count 16."""
    P = RHO.size
    mean = {
        "b0_per_n": np.full((P, T.size), 0.02) if b0_per_n is None else b0_per_n,
        "z": np.linspace(1, 4, P) if z is None else z,
        "gr": np.ones((P, R_EDGES.size - 1)) if gr is None else gr,
        "b0_per_np": np.full((P, T.size), 0.1) if b0_per_np is None else b0_per_np,
        "mean_cluster_size": np.full((P, T.size), 5.0) if mcs is None else mcs,
    }
    mean["b0"] = mean["b0_per_n"] * n
    sd = {k: np.full_like(v, std * (n if k == "b0" else 1.0)) for k, v in mean.items()}
    count = {k: np.full(v.shape, COUNT) for k, v in mean.items()}
    fm = T[np.argmax(mean["b0"], axis=1)]
    at_fm = mean["b0"].max(axis=1) if b0_at_fm is None else b0_at_fm
    return SimpleNamespace(mean=mean, std=sd, count=count, rho_target=RHO, thresholds=T,
                           r_bins=R_EDGES, fm=fm, b0_at_fm=at_fm, parameters={})


def entry(name, preset, s, *, n=1000, rp=0.2, mu=0.5, kt=0.0, sweep=None, rho_c=None):
    return EnsembleEntry(path=Path(name), summary=s, label=name, preset=preset, n=n, rp=rp,
                         mu=mu, kt=kt, vc=1e-4, static=kt > 0, sweep=sweep, snapshots=None,
                         rho_c=rho_c or {"b0": (NAN, NAN, NAN), "z": (NAN, NAN, NAN)})


def moving_peak(direction=-1):
    """B0/N(ρ, F̄): flat (0.02 up to F̄ = 3) below 0.75; above, a Gaussian peak whose centre
    moves by ``direction`` * 4 per unit ρ from 2.0 at ρ = 0.78 and whose width shrinks."""
    out = np.empty((RHO.size, T.size))
    for p, rho in enumerate(RHO):
        if rho < 0.75:
            out[p] = np.where(T <= 3.0, 0.02, 0.002)
        else:
            centre = 2.0 + direction * 4 * (rho - 0.78)
            sigma = 0.6 - 3.0 * (rho - 0.75)
            out[p] = 0.01 + 0.1 * np.exp(-((T - centre) ** 2) / (2 * sigma ** 2))
    return out


def rc(v, e=0.002):
    return {"b0": (v, v - e, v + e), "z": (v, v - e, v + e)}


def sources_with(mu_rho_c, *, peak_direction=-1, mono=True, size_shift=0.0):
    pk = entry("systems/poly-kinetic", "poly-kinetic", summary(b0_per_n=moving_peak(
        peak_direction)), rho_c=rc(0.80))
    ps = entry("systems/poly-static", "poly-static", summary(b0_per_n=moving_peak(
        peak_direction)), kt=3.9, rho_c=rc(mu_rho_c[-1]))
    entries = [pk, ps]
    for value, r in zip((0.0, 0.1, 0.2, 0.4), mu_rho_c[:-1]):
        entries.append(entry(f"mu/mu={value}", "poly-static", summary(), kt=3.9, mu=value,
                             sweep={"key": "mu", "value": value}, rho_c=rc(r)))
    entries.append(entry("size/n=2000", "poly-kinetic",
                         summary(b0_per_n=moving_peak(peak_direction) + size_shift, n=2000),
                         n=2000, rho_c=rc(0.80)))
    if mono:
        centres = 0.5 * (R_EDGES[1:] + R_EDGES[:-1])
        crystal = 1 + 4 * sum(np.exp(-((centres - r0) ** 2) / 0.001)
                              for r0 in C.CRYSTAL_PEAKS)
        hump = 100 - 4000 * (RHO - 0.8) ** 2
        mk = summary(b0_per_n=np.full((RHO.size, T.size), 0.005),
                     z=np.linspace(1, 5, RHO.size), gr=np.tile(crystal, (RHO.size, 1)),
                     b0_per_np=np.tile((0.05 + 10 * (RHO - 0.85) ** 2)[:, None], (1, T.size)),
                     b0_at_fm=hump)
        entries.append(entry("systems/mono-kinetic", "mono-kinetic", mk, rp=0.0))
        entries.append(entry("systems/mono-static", "mono-static", summary(), rp=0.0, kt=3.9))
    return FigureSources(entries)


def by_id(claims):
    return {c.id: c for c in claims}


def test_claims_on_hand_made_data_agree():
    claims = by_id(C.evaluate_claims(sources_with([0.83, 0.82, 0.81, 0.80, 0.795])))
    assert set(claims) == set(C.CLAIMS)
    for cid in ("rho_c_b0_mu_range", "rho_c_b0_mu_trend", "rho_c_z_mu_range",
                "rho_c_z_mu_trend", "rho_c_b0_equals_z", "b0_plateau_below_075",
                "b0_peak_moves_lower", "b0_peak_narrows", "b0_per_n_size_independent",
                "mono_kinetic_smaller_b0", "mono_kinetic_rise_fall",
                "mono_kinetic_b0_np_minimum", "mono_kinetic_higher_z",
                "mono_kinetic_crystalline_gr"):
        assert claims[cid].verdict == "agree", (cid, claims[cid].reason)
    # the base system joins the sweep at mu = 0.5
    assert "systems/poly-static" in claims["rho_c_b0_mu_range"].ensembles
    assert claims["rho_c_b0_mu_range"].details["values"]["mu=0.5"]["rho_c"] == 0.795
    # known peak positions: 2.0 at rho 0.78, 2.0 - 4 * 0.12 = 1.52 at rho 0.90
    peak = claims["b0_peak_moves_lower"].details
    assert peak["rho=0.78"]["F̄m"] == pytest.approx(2.0, abs=0.011)
    assert peak["rho=0.9"]["F̄m"] == pytest.approx(1.52, abs=0.011)
    assert claims["b0_peak_moves_lower"].value == pytest.approx(-4.0, abs=0.2)
    assert claims["mono_kinetic_b0_np_minimum"].value == pytest.approx(0.85, abs=1e-9)
    assert claims["mono_kinetic_rise_fall"].value == pytest.approx(0.8)
    # rp sweep absent: not tested, saying why
    assert claims["rho_c_b0_rp_range"].verdict == "not tested"
    assert "no rp sweep in this export" in claims["rho_c_b0_rp_range"].reason
    # equal data: no difference between static and kinetic clusters
    assert claims["static_more_clusters"].verdict == "not yet"
    assert claims["static_more_clusters"].value == pytest.approx(0.0)


def test_claims_on_hand_made_data_disagree():
    claims = by_id(C.evaluate_claims(sources_with([0.77, 0.79, 0.81, 0.84, 0.86],
                                                  peak_direction=+1, size_shift=0.01)))
    for cid in ("rho_c_b0_mu_range", "rho_c_b0_mu_trend", "b0_peak_moves_lower",
                "b0_per_n_size_independent"):
        assert claims[cid].verdict == "disagree", (cid, claims[cid].reason)
    # the reason states the numbers
    assert "0.770" in claims["rho_c_b0_mu_trend"].reason


def test_nan_rho_c_and_missing_systems_are_not_yet():
    claims = by_id(C.evaluate_claims(sources_with([0.83, NAN, 0.81, 0.80, 0.795], mono=False)))
    assert claims["rho_c_b0_mu_range"].verdict == "not yet"
    assert "no inflection found at μ = 0.1" in claims["rho_c_b0_mu_range"].reason
    assert claims["rho_c_b0_mu_trend"].verdict == "not yet"
    for cid in ("mono_kinetic_smaller_b0", "mono_kinetic_higher_z", "mono_kinetic_rise_fall"):
        assert claims[cid].verdict == "not tested"
        assert "not tested here (no mono-kinetic ensemble in this export)" in claims[cid].reason


def test_inflections_disagree_when_far_apart():
    src = sources_with([0.83, 0.82, 0.81, 0.80, 0.795])
    for e in src.entries:
        e.rho_c = {"b0": (0.80, 0.799, 0.801), "z": (0.76, 0.759, 0.761)}
    c = by_id(C.evaluate_claims(src))["rho_c_b0_equals_z"]
    assert c.verdict == "disagree" and c.value == pytest.approx(0.04)


# ----------------------------------------------------------------------------- on real files


def test_claims_on_the_tiny_reproduction(tiny_reproduction, tmp_path):
    claims = C.evaluate_claims([tiny_reproduction])
    assert [c.id for c in claims] == list(C.CLAIMS)
    assert all(c.verdict in C.VERDICTS and c.reason for c in claims)
    assert any("systems/poly-kinetic" in c.ensembles for c in claims)
    path = C.write_claims_json(claims, tmp_path / "claims.json", source="tiny")
    doc = json.loads(path.read_text())  # strict JSON: NaN written as null
    assert doc["format"] == "forcetopo-claims" and len(doc["claims"]) == len(claims)
    assert sum(doc["counts"].values()) == len(claims)
    back = C.read_claims_json(tmp_path)
    assert [(c.id, c.verdict, c.reason) for c in back] == [(c.id, c.verdict, c.reason)
                                                          for c in claims]
    table = C.claims_table(claims)
    assert table.count("\n| ") == len(claims)  # one row per claim after the header

    md = tmp_path / "doc.md"
    md.write_text("# title\n\n<!-- claims -->\nold\n<!-- /claims -->\n\nafter\n")
    C.fill_markdown(md, table)
    text = md.read_text()
    assert "\nold\n" not in text and text.endswith("<!-- /claims -->\n\nafter\n")
    assert C.CLAIMS[0] not in text and "| 1 |" in text
    md.write_text("no markers")
    with pytest.raises(InputError, match="no '<!-- claims -->'"):
        C.fill_markdown(md, table)


def test_claims_module_main(tiny_reproduction, tmp_path, capsys):
    assert claims_cli.main([str(tiny_reproduction), "--json", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("| # | the paper |") and (tmp_path / "c.json").exists()
    assert claims_cli.main([str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("Error: ") and err.count("\n") == 1


def test_range_verdict_counts_the_resolution():
    # 0.832 against <= 0.83 with a bootstrap error of 0.0007: 2.9 errors outside, but within
    # half the 0.005 snapshot spacing in rho
    assert C.range_verdict([0.80, 0.832], [0.0007, 0.0007], 0.79, 0.83) == "disagree"
    assert C.range_verdict([0.80, 0.832], [0.0007, 0.0007], 0.79, 0.83,
                           resolution=0.0025) == "agree"
    assert C.range_verdict([0.80, 0.834], [0.0007, 0.0007], 0.79, 0.83,
                           resolution=0.0025) == "not yet"  # 1.6 resolutions outside
    assert C.range_verdict([0.80, 0.836], [0.0007, 0.0007], 0.79, 0.83,
                           resolution=0.0025) == "disagree"  # 2.4 resolutions outside
    assert C.range_verdict([0.80, 0.836], [0.004, 0.004], 0.79, 0.83,
                           resolution=0.0025) == "not yet"  # a larger error wins


def test_rho_c_range_claim_uses_half_the_rho_spacing():
    src = sources_with([0.832, 0.82, 0.81, 0.80, 0.795])
    for e in src.entries:
        v = e.rho_c["b0"][0]
        e.rho_c = {"b0": (v, v - 0.0007, v + 0.0007), "z": (v, v - 0.0007, v + 0.0007)}
    c = by_id(C.evaluate_claims(src))["rho_c_b0_mu_range"]
    assert c.details["resolution"] == pytest.approx(0.0025)  # RHO is spaced by 0.005
    assert c.verdict == "agree", c.reason
    assert "0.79 ≲ ρ_c ≲ 0.83" in c.reason


@pytest.mark.parametrize("rho_min, verdict", [(0.88, "agree"), (0.82, "agree"),
                                               (0.89, "disagree"), (0.79, "disagree")])
def test_b0_np_minimum_position_limits(rho_min, verdict):
    # within 0.03 of 0.85 (inclusive, errors at least half the 0.005 grid spacing): agree;
    # 0.04 away: outside by more than two errors; 0.79: below the window, the curve only
    # rises through it (no minimum)
    src = sources_with([0.83, 0.82, 0.81, 0.80, 0.795])
    mk = src.system("mono-kinetic").summary
    mk.mean["b0_per_np"] = np.tile((0.05 + 100 * (RHO - rho_min) ** 2)[:, None], (1, T.size))
    c = by_id(C.evaluate_claims(src))["mono_kinetic_b0_np_minimum"]
    if verdict == "agree":
        assert c.value == pytest.approx(rho_min, abs=1e-9)
    assert c.verdict == verdict, c.reason
