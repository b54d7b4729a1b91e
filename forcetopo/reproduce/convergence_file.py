"""The exported convergence study (``convergence.json``, written by
:func:`forcetopo.reproduce.convergence.export_convergence`): its format, its reader and its
table. Kept apart from the study's runner so that the claims and the figures read an export
without importing the pipeline that makes one."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping

from ..ensemble.layout import CONVERGENCE_JSON, SUMMARY_H5
from ..errors import InputError

__all__ = ["JAMMING_POINT", "PEAK_RHO", "QUANTITIES", "CONVERGENCE_FORMAT", "CONVERGENCE_VERSION",
           "read_convergence", "convergence_table", "export_wall_rows"]

#: The point of B0/N(ρ, F̄) followed against N: where the two sizes of the ``machine`` run
#: differed most (right at jamming) [packing fraction, F̄].
JAMMING_POINT = (0.79, 1.6)

#: ρ of the B0(F̄) peak height followed (the dense state, away from jamming).
PEAK_RHO = 0.85

#: quantity -> (label, the open claim it answers).
QUANTITIES: dict[str, tuple[str, str]] = {
    "rho_c_b0": ("ρ_c from B0(ρ; F̄m)", "rho_c_*"),
    "rho_c_z": ("ρ_c from Z(ρ)", "rho_c_*"),
    "rho_c_offset": ("ρ_c(B0) − ρ_c(Z)", "rho_c_b0_equals_z"),
    "b0_per_n_jamming": (f"B0/N at ρ = {JAMMING_POINT[0]:g}, F̄ = {JAMMING_POINT[1]:g}",
                         "b0_per_n_size_independent"),
    "b0_per_n_peak": (f"max over F̄ of B0/N at ρ = {PEAK_RHO:g}", "b0_per_n_size_independent"),
    "b0_np_min_rho": ("ρ of the B0/Np minimum (F̄ = 1)", "mono_kinetic_b0_np_minimum"),
    "b0_np_rise": ("rise of B0/Np after its minimum (F̄ = 1)", "mono_kinetic_b0_np_minimum"),
}


CONVERGENCE_FORMAT = "forcetopo-convergence"
CONVERGENCE_VERSION = "1.0"


def read_convergence(path: str | Path) -> dict[str, Any]:
    """``convergence.json`` (a file, or a directory holding one) as a dict."""
    from ..errors import FormatError

    path = Path(path)
    if path.is_dir():
        path = path / CONVERGENCE_JSON
    if not path.exists():
        raise InputError(f"{str(path)!r} not found; run forcetopo reproduce --budget "
                         "convergence (it writes it)")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("format") != CONVERGENCE_FORMAT:
            raise ValueError("not a convergence file")
        doc["points"], doc["fits"], doc["budget"]  # noqa: B018 (required keys)
    except (ValueError, KeyError, TypeError) as exc:
        raise FormatError(f"{str(path)!r} is not a forcetopo convergence file ({exc})") from None
    return doc


def _pm(value: Any, error: Any, digits: int = 4) -> str:
    if value is None or not math.isfinite(float(value)):
        return "n/a"
    if error is None or not math.isfinite(float(error)):
        return f"{float(value):.{digits}f}"
    return f"{float(value):.{digits}f} ± {float(error):.{digits}f}"


def convergence_table(doc: Mapping[str, Any]) -> str:
    """The extrapolations of ``convergence.json`` as a markdown table."""
    b = doc["budget"]
    lines = [f"| system | quantity | at vc = {b['target_vc']:g}, N = {b['n_ref']} (measured) "
             f"| slope in vc | slope in 1/√N | at the paper's vc = {b['target_vc']:g}, "
             f"N = {b['target_n']} | model |", "|---|---|---|---|---|---|---|"]
    for preset, fits in doc["fits"].items():
        for k, f in fits.items():
            lines.append(
                f"| {preset} | {doc['quantities'].get(k, k)} | "
                f"{_pm(f.get('measured_at_target_vc'), f.get('measured_at_target_vc_error'))} | "
                f"{_pm(f.get('vc_slope'), f.get('vc_slope_error'), 1)} | "
                f"{_pm(f.get('n_slope'), f.get('n_slope_error'), 3)} | "
                f"{_pm(f.get('at_paper'), f.get('at_paper_error'))} | {f.get('model', '')} |")
    return "\n".join(lines) + "\n"


def export_wall_rows(directory: str | Path) -> str | None:
    """The wall model (``config["wall_rows"]``) of the first summary under an export or a
    reproduction directory; None when it holds no summary."""
    from ..ensemble.summary import read_summary
    from ..simulate.config import STORED_WALL_ROWS

    for path in sorted(Path(directory).rglob(SUMMARY_H5)):
        config = read_summary(path.parent).parameters.get("config", {}) or {}
        return str(config.get("wall_rows", STORED_WALL_ROWS))
    return None
