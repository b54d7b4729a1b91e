"""The claim rows tested as the paper states them (forcetopo.reproduce.claim_rows), the ρ
definition's systematic (forcetopo.reproduce.rho_definition), knife-edge verdicts and the
'not tested' verdict: hand-made summaries with known answers, each row once agreeing and once
disagreeing, then the committed data."""

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from forcetopo.figures.sources import EnsembleEntry, FigureSources
from forcetopo.reproduce import claim_rows as R
from forcetopo.reproduce import claims as C
from forcetopo.reproduce import claims_markdown as CM
from forcetopo.cli import claims as claims_cli
from forcetopo.reproduce import rho_definition as D
from forcetopo.reproduce import verdicts as V

RHO = np.round(np.arange(0.62, 0.9 + 1e-9, 0.005), 10)
T = np.round(np.arange(0.0, 4.0 + 1e-9, 0.02), 10)
COUNT = 16
ROOT = Path(__file__).resolve().parents[1]
MACHINE = ROOT / "data" / "reproduction" / "machine"


def network(rho_c, *, scale=1.0):
    """B0/N(ρ, F̄) that depends on ρ only through ρ − ρ_c: a peak at F̄ = 1.4 growing through
    jamming over a floor of 0.01."""
    x = (RHO - rho_c)[:, None]
    return scale * (0.01 + 0.08 / (1 + np.exp(-x / 0.01)) * np.exp(-((T - 1.4) ** 2) / 0.18))


def summary(n=1000, v_init=1e-3, std=0.003, **given):
    """A summary-like object with every quantity a row reads (each given one replaces its
    default); std ``std`` and count 16 everywhere (the standard error is std / 4)."""
    P = RHO.size
    mean = {"b0_per_n": network(0.80), "b0_per_np": np.full((P, T.size), 0.1),
            "mean_cluster_size": np.full((P, T.size), 10.0),
            "np": np.tile(np.linspace(0.9, 0.1, T.size), (P, 1)) * n,
            "z": np.linspace(1, 4, P)}
    mean.update(given)
    mean["b0"] = mean["b0_per_n"] * n
    sd = {k: np.full_like(v, std * (n if k in ("b0", "np") else 1.0)) for k, v in mean.items()}
    count = {k: np.full(v.shape, COUNT) for k, v in mean.items()}
    fm = T[np.argmax(mean["b0"], axis=1)]
    return SimpleNamespace(mean=mean, std=sd, count=count, rho_target=RHO, thresholds=T,
                           fm=fm, b0_at_fm=mean["b0"].max(axis=1),
                           parameters={"config": {"n": n, "rp": 0.2, "v_init": v_init}})


def rc(v, e=0.001):
    return {"b0": (v, v - e, v + e), "z": (v, v - e, v + e)}


def entry(name, preset, s, *, n=1000, rho_c=0.80, sweep=None):
    rp = 0.0 if preset.startswith("mono") else 0.2
    return EnsembleEntry(path=Path(name), summary=s, label=name, preset=preset, n=n, rp=rp,
                         mu=0.5, kt=3.9 if "static" in preset else 0.0, vc=1e-4,
                         static="static" in preset, sweep=sweep, snapshots=None,
                         rho_c=rc(rho_c))


SYSTEMS = ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static")


def sources(per_system=None, *, extra=()):
    per_system = per_system or {}
    entries = [entry(f"systems/{p}", p, per_system.get(p) or summary()) for p in SYSTEMS]
    return FigureSources(entries + list(extra))


def row(src, cid):
    return {c.id: c for c in C.evaluate_claims(src)}[cid]


# ----------------------------------------------------------------------------- ρ definition


def geometry(n, rp=0.2):
    return D.Geometry(n * math.pi / 4 * (1 + rp ** 2 / 12), 1.0, "n and rp")


def test_shifted_rho_is_the_area_over_the_moved_box():
    g = D.Geometry(100.0, 1.0, "test")
    assert D.shifted_rho(0.5, g, 0.0) == pytest.approx(0.5)
    assert D.shifted_rho(0.5, g, 0.5) == pytest.approx(100.0 / (math.sqrt(200.0) + 1.0) ** 2)
    assert D.shifted_rho(0.5, g, -0.25) == pytest.approx(100.0 / (math.sqrt(200.0) - 0.5) ** 2)
    # an error is carried by the local slope
    h = 1e-4
    slope = (D.shifted_rho(0.5 + h, g, 0.5) - D.shifted_rho(0.5 - h, g, 0.5)) / (2 * h)
    assert D.shifted_error(0.5, 0.01, g, 0.5) == pytest.approx(abs(slope) * 0.01, rel=1e-5)


def test_quarter_to_half_a_wall_diameter_is_a_factor_1_02_to_1_07():
    # "moving each wall's reference line by a quarter to half a wall diameter changes ρ by a
    # factor 1.02-1.07 at N = 1000-2000" (ρ ≈ 0.85)
    factors = {(n, s): D.rho_factor(0.85, geometry(n), s) for n in (1000, 2000)
               for s in (0.25, 0.5)}
    # the range's ends: a quarter diameter at N = 2000, half a diameter at N = 1000
    assert min(factors, key=factors.get) == (2000, 0.25)
    assert max(factors, key=factors.get) == (1000, 0.5)
    assert factors[2000, 0.25] == pytest.approx(1.0234, abs=1e-4)
    assert factors[1000, 0.5] == pytest.approx(1.0668, abs=1e-4)
    # the closed form: ρ/ρ_δ = ((L_in + 2 δ d_w) / L_in)² with L_in = √(A/ρ)
    for n in (1000, 2000):
        side = math.sqrt(geometry(n).area / 0.85)
        assert D.rho_factor(0.85, geometry(n), 0.5) == pytest.approx(((side + 1.0) / side) ** 2)
    assert D.rho_factor(0.85, geometry(1000), 0.5) > D.rho_factor(0.85, geometry(2000), 0.5)
    # inward moves raise ρ: the factor is below 1
    assert D.rho_factor(0.85, geometry(1000), -0.25) < 1


def test_shift_nulling_finds_the_wall_layer():
    # ρ_c is 0.80 at every N when measured with the lines moved out by 0.2: in forcetopo's
    # definition it then depends on N; the nulling shift recovers 0.2
    points = []
    for n in (500, 1000, 2000, 4000):
        g = geometry(n)
        inner = math.sqrt(g.area / 0.80) - 2 * 0.2
        points.append((g.area / inner ** 2, g))
    assert len({round(r, 6) for r, _ in points}) == 4
    assert D.shift_nulling(points) == pytest.approx(0.2, abs=1e-6)


def test_wall_diameter_is_the_simulation_s():
    from forcetopo.simulate.model import WALL_DISK_DIAMETER

    assert D.WALL_DISK_DIAMETER == WALL_DISK_DIAMETER


@pytest.mark.skipif(not (MACHINE / "systems").is_dir(), reason="no exported machine data")
def test_stored_geometry_matches_the_definition():
    """L_in of every exported snapshot (centre lines minus one wall diameter, from the stored
    wall positions) is sqrt(A / ρ) with A the stored disk area: the systematic is computed
    from the geometry the runs used."""
    import h5py

    for path in sorted(MACHINE.glob("systems/*/snapshots.h5")):
        with h5py.File(path, "r") as f:
            g = D.Geometry(float(f.attrs["disk_area"]), D.WALL_DISK_DIAMETER, "run file")
            for name in f["snapshots"]:
                s = f["snapshots"][name]
                left, right, bottom, top = s["wall_positions"][()]
                rho = float(s.attrs["rho"])
                assert right - left - 1.0 == pytest.approx(g.inner_size(rho), rel=1e-5)
                assert top - bottom - 1.0 == pytest.approx(g.inner_size(rho), rel=1e-5)


# ----------------------------------------------------------------------------- rules


def test_local_minimum_can_fail():
    se = np.full_like(RHO, 0.002)
    kw = dict(window=(0.80, 0.90), half_width=0.025, bandwidth=0.005)
    for centre in (0.82, 0.85, 0.88):
        fit = V.local_minimum(RHO, 0.05 + 100 * (RHO - centre) ** 2, se, **kw)
        assert fit["verdict"] == "agree" and fit["vertex"] == pytest.approx(centre, abs=1e-9)
        assert fit["slope_left"] < 0 < fit["slope_right"]
    # still falling at the end of the window: no minimum, and the test says so
    assert V.local_minimum(RHO, 0.3 - 2.0 * RHO, se, **kw)["verdict"] == "disagree"
    # a decay that flattens out without turning: no minimum either
    decay = 0.02 + 0.2 * np.exp(-(RHO - 0.80) / 0.02)
    assert V.local_minimum(RHO, decay, se, **kw)["verdict"] == "disagree"
    # a maximum is no minimum
    assert V.local_minimum(RHO, 1 - 100 * (RHO - 0.85) ** 2, se, **kw)["verdict"] == "disagree"


def test_margins_mark_knife_edge_verdicts():
    m = []
    # 0.005 outside with an error of 0.0025: on the disagree boundary (round-off decides)
    assert V.range_verdict([0.835], [0.0025], 0.79, 0.83, margins=m, rho=True) in (
        "not yet", "disagree")
    assert V.knife_edge(m)
    m = []
    assert V.range_verdict([0.81], [0.0025], 0.79, 0.83, margins=m, rho=True) == "agree"
    assert not V.knife_edge(m)
    m = []
    assert V.difference_verdict(0.2001, 0.1, expect=+1, margins=m) == "agree"
    assert V.knife_edge(m)
    m = []
    assert V.difference_verdict(0.5, 0.1, expect=+1, margins=m) == "agree"
    assert not V.knife_edge(m)


def test_trend_floor_keeps_a_sub_resolution_step_from_breaking_monotony():
    x, v = [0.0, 0.1, 0.2, 0.4, 0.5], [0.835, 0.820, 0.805, 0.810, 0.806]
    e = [0.001] * 5
    assert V.trend_verdict(x, v, e, expect=-1)[0] == "disagree"  # a step up of 0.005
    assert V.trend_verdict(x, v, e, expect=-1, floor=0.0025)[0] == "agree"


# ----------------------------------------------------------------------------- the rows


def sizes(rho_c_2000, *, scale=1.0):
    big = summary(n=2000, b0_per_n=network(rho_c_2000, scale=scale))
    return sources(extra=[entry("size/n=2000", "poly-kinetic", big, n=2000,
                                rho_c=rho_c_2000)])


def test_size_row_collapses_on_rho_minus_rho_c_and_reports_rho_c_of_n():
    c = row(sizes(0.805), "b0_per_n_size_independent")
    assert c.verdict == "agree", c.reason
    slope = (0.805 - 0.80) / (1 / math.sqrt(2000) - 1 / math.sqrt(1000))
    got = c.details["rho_c_slope_inv_sqrt_n"]["b0"]["slope"]
    assert got == pytest.approx(slope, rel=1e-6)
    assert "moves as" in c.reason and "wall-layer" in c.reason
    # a B0/N 50 % larger at N = 2000 does not collapse
    c = row(sizes(0.80, scale=1.5), "b0_per_n_size_independent")
    assert c.verdict == "disagree", c.reason


def test_size_row_without_a_second_size_is_not_tested():
    c = row(sources(), "b0_per_n_size_independent")
    assert c.verdict == "not tested" and "one size only" in c.reason


def mono_kinetic(b0_per_np):
    return sources({"mono-kinetic": summary(b0_per_np=np.tile(b0_per_np[:, None],
                                                              (1, T.size)))})


@pytest.mark.parametrize("curve, verdict", [
    (0.05 + 10 * (RHO - 0.85) ** 2, "agree"),
    (0.05 + 10 * (RHO - 0.87) ** 2, "agree"),
    (0.05 + 10 * (RHO - 0.895) ** 2, "disagree"),   # 0.045 from 0.85: outside ± 0.03
    (0.5 - 0.5 * RHO, "disagree"),                  # falls to the end: no minimum
])
def test_b0_np_minimum_row(curve, verdict):
    c = row(mono_kinetic(curve), "mono_kinetic_b0_np_minimum")
    assert c.verdict == verdict, c.reason
    assert c.depends_on_rho_definition is not None  # a ρ position: the alternatives ran


def test_clusters_shrink_row():
    falling = np.tile((40 - 30 * (RHO - 0.80) / 0.10)[:, None], (1, T.size))
    per = {p: summary(mean_cluster_size=falling) for p in SYSTEMS}
    assert row(sources(per), "clusters_shrink_above_jamming").verdict == "agree"
    rising = np.tile((10 + 30 * (RHO - 0.80) / 0.10)[:, None], (1, T.size))
    per = {p: summary(mean_cluster_size=rising) for p in SYSTEMS}
    assert row(sources(per), "clusters_shrink_above_jamming").verdict == "disagree"


def test_small_rho_drop_row():
    n = 1000
    few = summary()
    few.mean["np"][:, 0] = 0.1 * n  # 10 % carry force: B0(0)/N = 0.9 + B0(F̄>0)/N
    c = row(sources({"poly-kinetic": few}), "b0_drop_at_small_rho")
    assert c.verdict == "agree", c.reason
    assert c.value == pytest.approx(network(0.80)[0, 0] / (0.9 + network(0.80)[0, 0]),
                                    rel=1e-6)
    every = summary()
    every.mean["np"][:, 0] = n  # every disk carries force: no drop at all
    c = row(sources({"poly-kinetic": every}), "b0_drop_at_small_rho")
    assert c.verdict == "disagree" and c.value == pytest.approx(1.0)


def test_np_similar_row():
    assert row(sources(), "np_similar_below_08").verdict == "agree"
    other = summary()
    other.mean["np"] = other.mean["np"] + 0.3 * 1000
    c = row(sources({"mono-static": other}), "np_similar_below_08")
    assert c.verdict == "disagree" and c.value == pytest.approx(0.3)


def peaks(poly, mono):
    return summary(b0_per_n=network(0.80, scale=poly)), summary(b0_per_n=network(0.80,
                                                                                 scale=mono))


def test_polydispersity_static_row():
    ps, ms = peaks(1.2, 1.0)   # +20 % with static friction
    pk, mk = peaks(3.0, 1.0)   # +200 % with kinetic friction
    per = {"poly-static": ps, "mono-static": ms, "poly-kinetic": pk, "mono-kinetic": mk}
    c = row(sources(per), "polydispersity_slight_static")
    assert c.verdict == "agree", c.reason
    assert c.details["static_relative"] == pytest.approx(0.2, rel=1e-6)
    ps, ms = peaks(3.0, 1.0)   # as large as the kinetic one: not "only slightly"
    per.update({"poly-static": ps, "mono-static": ms})
    assert row(sources(per), "polydispersity_slight_static").verdict == "disagree"


def vinit_sources(offset):
    extra = [entry(f"vinit/{p}", p, summary(v_init=1e-2, b0_per_n=network(0.80) + offset))
             for p in SYSTEMS]
    return sources(extra=extra)


def test_vinit_row():
    c = row(sources(), "vinit_independent")
    assert c.verdict == "not tested"
    assert c.reason == "not tested here (no vinit ensembles in this export)."
    c = row(vinit_sources(0.0), "vinit_independent")
    assert c.verdict == "agree", c.reason
    assert len(c.ensembles) == 8
    assert row(vinit_sources(0.01), "vinit_independent").verdict == "disagree"


def test_vinit_ensembles_stay_out_of_the_other_rows():
    plain = {c.id: c for c in C.evaluate_claims(sources())}
    mixed = {c.id: c for c in C.evaluate_claims(vinit_sources(0.05))}
    for cid in ("b0_per_n_size_independent", "rho_c_b0_equals_z", "b0_peak_moves_lower",
                "np_similar_below_08"):
        assert (plain[cid].verdict, plain[cid].reason) == (mixed[cid].verdict,
                                                            mixed[cid].reason)


def test_a_two_system_export_tests_only_its_rows():
    """The paper-point export: poly-kinetic and poly-static at N = 2000, nothing else."""
    entries = [entry(f"systems/{p}", p, summary(n=2000), n=2000)
               for p in ("poly-kinetic", "poly-static")]
    claims = {c.id: c for c in C.evaluate_claims(FigureSources(entries))}
    needs_more = ("rho_c_b0_mu_range", "rho_c_z_rp_trend", "b0_per_n_size_independent",
                  "mono_kinetic_smaller_b0", "mono_kinetic_b0_np_minimum",
                  "mono_kinetic_crystalline_gr", "polydispersity_slight_static",
                  "vinit_independent")
    for cid in needs_more:
        assert claims[cid].verdict == "not tested", (cid, claims[cid].reason)
        assert claims[cid].reason.startswith("not tested here (")
    for cid in ("rho_c_b0_equals_z", "b0_peak_moves_lower", "static_more_clusters",
                "clusters_shrink_above_jamming", "np_similar_below_08",
                "b0_drop_at_small_rho"):
        assert claims[cid].verdict != "not tested", (cid, claims[cid].reason)


# ----------------------------------------------------------------------------- ρ definition


def sweep_sources(values):
    extra = [entry(f"mu/mu={m}", "poly-static", summary(), rho_c=r,
                   sweep={"key": "mu", "value": m}) for m, r in zip((0.0, 0.1, 0.2, 0.4),
                                                                    values[:-1])]
    per = sources(extra=extra)
    per.system("poly-static").rho_c = rc(values[-1])
    return per


def test_a_rho_position_verdict_names_its_dependence_on_the_definition():
    c = row(sweep_sources([0.825, 0.82, 0.815, 0.81, 0.80]), "rho_c_b0_mu_range")
    assert c.verdict == "agree"
    # each wall's line half a diameter out lowers ρ by about 7 % at N = 1000: below 0.79
    assert c.rho_definition["½ d_w out"]["verdict"] == "disagree"
    assert c.depends_on_rho_definition is True
    expected = max(abs(D.shifted_rho(0.80, geometry(1000), s) - 0.80) for s in D.RHO_SHIFTS)
    assert c.rho_systematic == pytest.approx(expected, rel=1e-6)
    cell = CM._verdict_cell(c)
    assert cell.startswith("**agree**; depends on the ρ definition (") and "½ d_w out" in cell
    # the rows that compare systems at equal ρ carry no ρ systematic
    other = row(sweep_sources([0.825, 0.82, 0.815, 0.81, 0.80]), "static_more_clusters")
    assert other.depends_on_rho_definition is None and math.isnan(other.rho_systematic)


def test_a_verdict_on_its_boundary_is_knife_edge():
    # μ = 0 at 0.835: 0.005 above the range, exactly 2 floored errors (0.0025)
    c = row(sweep_sources([0.835, 0.82, 0.815, 0.81, 0.80]), "rho_c_b0_mu_range")
    assert c.knife_edge and "(knife-edge)" in CM._verdict_cell(c)
    c = row(sweep_sources([0.82, 0.815, 0.81, 0.805, 0.80]), "rho_c_b0_mu_range")
    assert c.verdict == "agree" and not c.knife_edge


def test_table_counts_and_json_round_trip(tmp_path):
    claims = C.evaluate_claims(sweep_sources([0.825, 0.82, 0.815, 0.81, 0.80]))
    table = C.claims_table(claims)
    last = table.strip().splitlines()[-1]
    counts = {v: sum(c.verdict == v for c in claims) for v in V.VERDICTS}
    assert last.startswith(f"{counts['agree']} agree, {counts['disagree']} disagree, "
                           f"{counts['not yet']} not yet, {counts['not tested']} not tested;")
    C.write_claims_json(claims, tmp_path / "claims.json")
    back = C.read_claims_json(tmp_path)
    for a, b in zip(claims, back):
        assert (a.verdict, a.knife_edge, a.depends_on_rho_definition) == \
            (b.verdict, b.knife_edge, b.depends_on_rho_definition)
        assert (math.isnan(a.rho_systematic) and math.isnan(b.rho_systematic)) or \
            a.rho_systematic == pytest.approx(b.rho_systematic)


def test_measured_column_holds_the_paper_point_s_tested_rows_only():
    """The column "measured at the paper's N and vc": a two-system export's verdict and number
    where its systems allow the row, "not run" where they do not (here: mono-kinetic)."""
    two = FigureSources([entry(f"systems/{p}", p, summary()) for p in ("poly-kinetic",
                                                                        "poly-static")])
    point = C.evaluate_claims(two)
    ids = [c.id for c in point]
    cells = C.measured_column(point, ids)
    by_id = {c.id: c for c in point}
    assert by_id["mono_kinetic_smaller_b0"].verdict == "not tested"
    assert cells["mono_kinetic_smaller_b0"] == "not run"
    c = by_id["static_more_clusters"]
    assert c.verdict != "not tested"
    assert cells[c.id] == f"**{c.verdict}**: {c.measured}"
    assert set(C.measured_column(None, ids).values()) == {"not run"}
    table = C.claims_table(point, None, cells)
    assert table.splitlines()[0].endswith("| why | measured at the paper's N and vc |")
    assert all(line.count(" | ") == 7 for line in table.splitlines()[2:-2])  # 8 cells


# ----------------------------------------------------------------------------- committed data


@pytest.mark.skipif(not (MACHINE / "systems").is_dir(), reason="no exported machine data")
def test_committed_data_regenerate_the_table_byte_for_byte(capsys):
    """``python -m forcetopo.reproduce.claims data/reproduction/machine`` prints the table of
    docs/reproduction.md exactly."""
    text = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    start, end = text.index(C.MARK_START) + len(C.MARK_START) + 1, text.index(C.MARK_END)
    assert claims_cli.main([str(MACHINE)]) == 0
    assert capsys.readouterr().out == text[start:end]


def test_b0_np_minimum_with_an_undetermined_threshold_stays_open():
    curve = np.tile((0.05 + 10 * (RHO - 0.85) ** 2)[:, None], (1, T.size))
    curve[:, np.argmin(np.abs(T - 3.0))] = np.nan  # no disk above F̄ = 3
    src = sources({"mono-kinetic": summary(b0_per_np=curve)})
    c = row(src, "mono_kinetic_b0_np_minimum")
    assert c.verdict == "not yet" and "F̄=3: undetermined" in c.reason
    assert c.value == pytest.approx(0.85, abs=1e-9)  # the others still find it
