"""Outputs of a comparison: ``compare.csv``, ``compare-distances.csv``,
``compare-curves.csv``, one PNG per photo, and the printed table. Every file is written
atomically (``forcetopo.raster.atomic_write``)."""

from __future__ import annotations

import csv
import math
import os

import numpy as np

from .curves import QUANTITIES, SimulatedCurves

__all__ = ["COMPARE_COLUMNS", "DISTANCE_COLUMNS", "CURVE_COLUMNS", "write_compare_csv",
           "write_distances_csv", "write_curves_csv", "write_provenance_json",
           "plot_comparison", "comparison_figure", "format_table",
           "plot_names", "within_level_runs", "rho_c_marks", "mark_rho_c"]

COMPARE_COLUMNS = (
    "photo", "n_disks", "quantities", "fbar_max", "rho_best", "distance", "spread",
    "distance_over_spread", "rho_low", "rho_high", "rho_second", "distance_second",
    "field", "resolution", "repainted", "min_hole_area", "ensemble", "n_sim",
    # with --metric (empty otherwise): the rho whose persistence diagrams are closest
    "metric", "rho_best_diagrams", "distance_diagrams",
    # what was compared: g2-disks (G²/<G²> against F/<F>), as-photo, solved
    "mode",
    # how the disks were had (centers, disks, find_disks, hough; solved), the warnings
    "detection", "warnings",
)
DISTANCE_COLUMNS = ("photo", "rho", "d", "d_b0", "d_b1", "spread",
                    # with --metric (empty otherwise): the persistence-diagram distance
                    "d_diagrams", "d_diagrams_pd0", "d_diagrams_pd1")
CURVE_COLUMNS = ("photo", "threshold", "b0", "b1", "b1_raw", "n_disks", "b0_per_n",
                 "b1_per_n")

_G2 = r"$G^2/\langle G^2\rangle$"
_F = r"$F/\langle F\rangle$"
#: Per mode: what the threshold is on the photo's and on the simulation's side.
_AXIS_LABELS = {"g2-disks": (_G2, _F), "as-photo": (_G2, "rendered " + _G2),
                "solved": ("solved " + _F, _F)}
_MODE_TITLES = {"g2-disks": "photo G²/<G²> against F/<F>",
                "as-photo": "photo G²/<G²> against the ensemble rendered as the photo",
                "solved": "photo solved F/<F> against F/<F>"}

#: Neighbouring ρ drawn next to the best one in the plots [1].
_NEIGHBOUR_STEP = 0.05


def _num(value) -> str:
    value = float(value)
    return "" if not math.isfinite(value) else repr(value)


def _write_rows(path, columns, rows):
    from ..raster import atomic_write

    with atomic_write(path, "w") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(columns)
        writer.writerows(rows)


def write_compare_csv(path, comparisons, sim: SimulatedCurves) -> None:
    """``compare.csv``: one row per photo (columns :data:`COMPARE_COLUMNS`)."""
    rows = []
    for c in comparisons:
        m, cur = c.match, c.curves
        ratio = m.distance / m.spread if m.spread > 0 else math.nan
        ref = c.reference or sim
        i = int(np.argmin(np.abs(ref.rho - m.rho_best)))
        rows.append([c.path, cur.n_disks, "+".join(c.profile.quantities),
                     _num(c.profile.fbar_max), _num(m.rho_best), _num(m.distance),
                     _num(m.spread), _num(ratio), _num(m.rho_low), _num(m.rho_high),
                     _num(m.rho_second), _num(m.distance_second), c.disks.field,
                     _num(cur.resolution), int(cur.repainted), cur.min_hole_area,
                     sim.source, _num(ref.n[i])]
                    + _diagram_cells(c.diagrams) + [c.mode, _detection_cell(c),
                                                    " | ".join(c.warnings)])
    _write_rows(path, COMPARE_COLUMNS, rows)


def _detection_cell(c) -> str:
    if c.mode == "solved":
        return "solved"
    return "" if c.disks.detection is None else str(c.disks.detection["method"])


def _diagram_cells(diagrams) -> list:
    if diagrams is None:
        return ["", "", ""]
    return [diagrams.metric, _num(diagrams.rho_best), _num(diagrams.distance)]



def write_distances_csv(path, comparisons) -> None:
    """``compare-distances.csv``: the whole ``d(ρ)`` of every photo (one row per photo and ρ)."""
    rows = []
    for c in comparisons:
        p = c.profile
        at = {} if c.diagrams is None else {round(float(r), 6): k
                                            for k, r in enumerate(c.diagrams.rho)}
        for k, rho in enumerate(p.rho):
            j = at.get(round(float(rho), 6))
            dg = (["", "", ""] if j is None else
                  [_num(c.diagrams.d[j]), _num(c.diagrams.d_pd0[j]), _num(c.diagrams.d_pd1[j])])
            rows.append([c.path, _num(rho), _num(p.d[k]), _num(p.by_quantity["b0"][k]),
                         _num(p.by_quantity["b1"][k]), _num(p.spread[k])] + dg)
    _write_rows(path, DISTANCE_COLUMNS, rows)


def write_curves_csv(path, comparisons) -> None:
    """``compare-curves.csv``: every photo's Betti curves (one row per photo and threshold)."""
    rows = []
    for c in comparisons:
        cur = c.curves
        for k, t in enumerate(cur.thresholds):
            rows.append([c.path, _num(t), int(cur.b0[k]), int(cur.b1[k]), int(cur.b1_raw[k]),
                         cur.n_disks, _num(cur.b0[k] / cur.n_disks),
                         _num(cur.b1[k] / cur.n_disks)])
    _write_rows(path, CURVE_COLUMNS, rows)


def write_provenance_json(path, comparisons, sim: SimulatedCurves) -> None:
    """``compare.json``: the forcetopo version, the ensemble and its ρ_c, and per photo what
    was compared (``mode``), how (options, solution file, renders) and the warnings of its
    match."""
    import json

    from .. import __version__
    from .._atomic import write_text_atomically

    record = {"forcetopo": __version__, "ensemble": sim.source,
              "rho_c_b0": _json_number(sim.rho_c_b0), "rho_c_z": _json_number(sim.rho_c_z),
              "photos": [{"photo": c.path, "mode": c.mode,
                          "quantities": list(c.profile.quantities),
                          "fbar_max": c.profile.fbar_max, "rho_best": c.match.rho_best,
                          "warnings": list(c.warnings), **c.provenance}
                         for c in comparisons]}
    write_text_atomically(path, json.dumps(record, indent=1, default=str) + "\n")


def _json_number(value):
    value = float(value)
    return value if math.isfinite(value) else None


def plot_names(paths) -> dict:
    """A unique PNG stem per photo: its file name without extension, ``-2``, ... on repeats."""
    names, seen = {}, {}
    for path in paths:
        stem = os.path.splitext(os.path.basename(path))[0] or "photo"
        seen[stem] = seen.get(stem, 0) + 1
        names[path] = stem if seen[stem] == 1 else f"{stem}-{seen[stem]}"
    return names


def within_level_runs(rho, d, level: float) -> list[tuple[float, float]]:
    """The ρ intervals where ``d(ρ) <= level``, each run of such ρ targets widened by half a
    grid step on either side (a lone ρ gets a visible band).

    Parameters
    ----------
    rho : (P,) array of float
        ρ targets, increasing [1].
    d : (P,) array of float
        The distance at each [B/N].
    level : float
        ``distance + spread`` of the best match [B/N].

    Returns
    -------
    list of (float, float)
        ``(rho_from, rho_to)`` per run, in order; a bump of ``d`` above ``level`` between
        two runs is not covered (the plot shades only the ρ within the level).
    """
    rho = np.asarray(rho, dtype=float)
    inside = np.asarray(d, dtype=float) <= level
    step = float(np.min(np.diff(rho))) if rho.size > 1 else 0.005
    runs, k = [], 0
    while k < rho.size:
        if not inside[k]:
            k += 1
            continue
        j = k
        while j + 1 < rho.size and inside[j + 1]:
            j += 1
        runs.append((float(rho[k] - step / 2), float(rho[j] + step / 2)))
        k = j + 1
    return runs


def rho_c_marks(sim: SimulatedCurves) -> list[tuple[str, float]]:
    """The ensemble's jamming densities drawn on ``d(ρ)``: ``("B0", ρ_c)`` from the
    inflection of ``B0(ρ; F̄m)`` and ``("Z", ρ_c)`` from that of ``Z(ρ)``, those known."""
    return [(name, float(v)) for name, v in (("B0", sim.rho_c_b0), ("Z", sim.rho_c_z))
            if math.isfinite(v)]


def mark_rho_c(ax, sim: SimulatedCurves) -> list[float]:
    """Draw the ensemble's ρ_c (:func:`rho_c_marks`) on the ``d(ρ)`` axes as vertical lines,
    or say in the axes that the ensemble's summary has none; return the ρ_c drawn."""
    marks = rho_c_marks(sim)
    for (name, value), style in zip(marks, ("-.", (0, (1, 1.5)))):
        ax.axvline(value, color="C1", lw=1.0, ls=style,
                   label=fr"$\rho_c$ ({name}) = {value:.3f}")
    if not marks:
        ax.text(0.98, 0.02, r"$\rho_c$: none in the ensemble summary", ha="right",
                transform=ax.transAxes, fontsize="x-small", color="C1")
    return [v for _, v in marks]


def plot_comparison(path, comparison, sim: SimulatedCurves) -> None:
    """One PNG of :func:`comparison_figure`, written atomically."""
    from ..raster import atomic_write

    fig = comparison_figure(comparison, sim)
    with atomic_write(path) as f:
        fig.savefig(f, format="png", dpi=110)


def comparison_figure(comparison, sim: SimulatedCurves):
    """The photo's ``B0/N`` and ``B1/N`` over the ensemble's at the best ρ (band: ± one
    standard deviation over realizations) and at ρ_best ± 0.05, and ``d(ρ)`` with the best
    and second minimum, the level and range within the spread (or a note that there is no
    spread), and the ensemble's ρ_c (:func:`mark_rho_c`).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes: ``B0/N``, ``B1/N``, ``d(ρ)`` (a fourth, twin of the third, with
        ``metric``).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    c, m = comparison, comparison.match
    ensemble, sim = sim, c.reference or sim
    photo_axis, sim_axis = _AXIS_LABELS.get(c.mode, _AXIS_LABELS["g2-disks"])
    fig = Figure(figsize=(12, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    t = sim.thresholds
    ib = int(np.argmin(np.abs(sim.rho - m.rho_best)))
    neighbours = []
    for target in (m.rho_best - _NEIGHBOUR_STEP, m.rho_best + _NEIGHBOUR_STEP):
        j = int(np.argmin(np.abs(sim.rho - target)))
        if j != ib and abs(sim.rho[j] - target) < _NEIGHBOUR_STEP / 2 and j not in neighbours:
            neighbours.append(j)
    for ax, q, label in zip(axes[:2], QUANTITIES, ("$B_0/N$", "$B_1/N$")):
        mean, std = sim.mean[q][ib], sim.std[q][ib]
        ax.plot(t, mean, color="C0", lw=1.5, label=fr"simulation $\rho$ = {sim.rho[ib]:.3f}")
        if np.any(np.isfinite(std)):
            ax.fill_between(t, mean - std, mean + std, color="C0", alpha=0.25, lw=0)
        for j, style in zip(neighbours, ("--", ":")):
            ax.plot(t, sim.mean[q][j], style, color="C0", lw=1,
                    label=fr"simulation $\rho$ = {sim.rho[j]:.3f}")
        ax.step(c.curves.thresholds, c.curves.per_disk(q), where="post", color="k", lw=1.2,
                label=f"photo (N = {c.curves.n_disks})")
        ax.axvline(c.profile.fbar_max, color="0.6", lw=0.8, ls=":")
        ax.set_xlim(0, min(float(t.max()), 1.2 * c.profile.fbar_max))
        ax.set_xlabel(fr"threshold $\bar F$ (simulation {sim_axis}, photo {photo_axis})",
                      fontsize="small")
        ax.set_ylabel(label)
    axes[0].legend(fontsize="x-small")
    ax = axes[2]
    p = c.profile
    ax.plot(p.rho, p.d, color="k", lw=1.2, label=f"d({'+'.join(p.quantities)})")
    if math.isfinite(m.spread):
        ax.axhline(m.distance + m.spread, color="C3", lw=0.8, ls="--",
                   label="best + simulated spread")
        for lo, hi in within_level_runs(p.rho, p.d, m.distance + m.spread):
            ax.axvspan(lo, hi, color="C3", alpha=0.12, lw=0)
    else:
        ax.text(0.02, 0.98, "no spread (one realization): no range", transform=ax.transAxes,
                fontsize="x-small", va="top", color="C3")
    ax.plot([m.rho_best], [m.distance], "o", color="C3", label=fr"best $\rho$ = {m.rho_best:.3f}")
    if math.isfinite(m.rho_second):
        ax.plot([m.rho_second], [m.distance_second], "s", mfc="none", color="C3",
                label=fr"second $\rho$ = {m.rho_second:.3f}")
    mark_rho_c(ax, ensemble)
    ax.set_xlabel(r"packing fraction $\rho$")
    ax.set_ylabel(r"distance $d(\rho)$ [B/N, rms over $\bar F$]")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="x-small")
    if c.diagrams is not None:  # the persistence-diagram distance, on its own axis
        dg = c.diagrams
        twin = ax.twinx()
        twin.plot(dg.rho, dg.d, color="C2", lw=1.0, label=f"diagrams ({dg.metric})")
        twin.plot([dg.rho_best], [dg.distance], "D", color="C2",
                  label=fr"closest diagrams $\rho$ = {dg.rho_best:.3f}")
        twin.set_ylabel(f"diagram distance ({dg.metric}) " + r"[$\bar F$]", color="C2")
        twin.set_ylim(bottom=0)
        twin.legend(fontsize="x-small", loc="lower right")
    fig.suptitle(f"{os.path.basename(c.path)} against {sim.source} ({_MODE_TITLES[c.mode]})",
                 fontsize="medium")
    return fig


def format_table(comparisons) -> str:
    """The result table printed by ``forcetopo compare`` (one line per photo; the ρ range is
    ``n/a (1 realization)`` without a spread, never a zero-width range; ``field`` the
    photo's illumination, as given or chosen by ``--field auto``, or ``solved``)."""
    head = (f"{'photo':<24} {'N':>5} {'rho_best':>8} {'d':>8} {'spread':>8} "
            f"{'rho range':>19} {'rho_2nd':>8} {'d_2nd':>8} {'field':<6} mode")
    lines = [head]
    for c in comparisons:
        m = c.match

        def f(v, fmt):
            return format(v, fmt) if math.isfinite(v) else "-"
        span = (f"{m.rho_low:>12.3f}-{m.rho_high:<6.3f}" if math.isfinite(m.rho_low)
                else f"{_no_range(c):>19}")
        lines.append(f"{os.path.basename(c.path)[:24]:<24} {c.curves.n_disks:>5} "
                     f"{m.rho_best:>8.3f} {m.distance:>8.4f} {f(m.spread, '8.4f'):>8} "
                     f"{span} {f(m.rho_second, '8.3f'):>8} "
                     f"{f(m.distance_second, '8.4f'):>8} {c.disks.field:<6} {c.mode}")
    return "\n".join(lines)


def _no_range(comparison) -> str:
    """What the table prints for a ρ range that is not defined (no spread)."""
    count = comparison.profile.count
    if count is not None:
        rho = np.asarray(comparison.profile.rho, dtype=float)
        i = int(np.argmin(np.abs(rho - comparison.match.rho_best)))
        if int(np.asarray(count)[i]) <= 1:
            return "n/a (1 realization)"
    return "n/a (no spread)"
