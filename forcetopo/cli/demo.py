"""``forcetopo demo``: a small compression, its analysis and two figures, end to end."""

from __future__ import annotations

import argparse
import math
import shlex
import sys

from .. import defaults
from ..defaults import DEMO_N, DEMO_VC
from ._parser import command


#: ``forcetopo demo --help``: the one-line summary and the description.
HELP = "run a small compression, analyse it and draw two figures (15 s; about a minute the first time)"
DESCRIPTION = (
    f"Compress {DEMO_N} poly-kinetic disks from rho=0.60 to 0.90 with walls at "
    f"vc={DEMO_VC:g} (the paper: 2.5e-5), measure B0, B1, Z, ... at every snapshot, "
    "and draw a Fig. 1-style snapshot (DIR/fig1.png) and a Fig. 2-style plot "
    "(DIR/fig2.png) from the one-realization ensemble in DIR/ensemble/ "
    "(docs/demo.md). A rerun replaces an earlier demo's outputs once it has finished; "
    "after Ctrl-C the same command continues."
)


def _declare(p) -> None:
    """The options of ``forcetopo demo``."""
    p.add_argument("--out", default=defaults.DEMO_OUT, metavar="DIR",
                   help=f"directory for the output (default ./{defaults.DEMO_OUT}; created)")
    p.add_argument("--n", type=int, default=DEMO_N, help=f"number of disks (default {DEMO_N})")
    p.add_argument("--vc", type=float, default=DEMO_VC,
                   help=f"wall speed [d_ave/tau_c] (default {DEMO_VC:g})")
    p.add_argument("--seed", type=int, default=defaults.SEED,
                   help=f"root seed; the run's seed is derived from it (default {defaults.SEED})")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")


add_parser = command("demo", _declare, help=HELP, description=DESCRIPTION)


def _num(value: float, fmt: str = ".3f") -> str:
    return format(value, fmt) if math.isfinite(value) else "nan"


def _command(args: argparse.Namespace) -> str:
    words = ["forcetopo", "demo", "--out", args.out]
    if args.n != DEMO_N:
        words += ["--n", str(args.n)]
    if args.vc != DEMO_VC:
        words += ["--vc", repr(args.vc)]
    if args.seed != defaults.SEED:
        words += ["--seed", str(args.seed)]
    return " ".join(shlex.quote(w) for w in words)


def _lines(result) -> list[str]:
    from ..demo import DEMO_FIGURES, FM_RHO

    h = result.headline
    lines = []
    for stem, path in result.figures.items():
        lines.append(f"{stem}: {path.resolve()} ({DEMO_FIGURES[stem][2]})")
    for stem, reason in result.skipped.items():
        lines.append(f"{stem}: not drawn ({reason})")
    lines += [
        f"summary: {result.summary.resolve()} (ensemble means over (rho, F/<F>): B0, B1, Z, "
        "Np, P(F), g(r), ...; summary.csv beside it; docs/ensemble.md)",
        f"run: {result.run_file.resolve()} ({h.snapshots} snapshots, {result.steps:,} steps; "
        "HDF5, docs/file-format.md)",
        f"rho: {_num(h.rho_first)} to {_num(h.rho_last)} ({h.snapshots} snapshots)",
        f"B0 peak: {h.b0_peak:.0f} clusters, B0/N = {_num(h.b0_peak_per_n, '.4f')}, "
        f"at rho = {_num(h.b0_peak_rho)}, F/<F> = {_num(h.b0_peak_fbar, '.2f')}",
    ]
    if math.isfinite(h.fm):
        lines.append(f"Fm at rho = {h.fm_rho:.3f}: F/<F> = {h.fm:.2f} "
                     f"(B0 = {h.b0_at_fm:.0f}, B0/N = {h.b0_at_fm / h.n:.4f})")
    else:
        lines.append(f"Fm at rho = {FM_RHO}: none (the run did not reach it)")
    parts = []
    for key, what in (("b0", "B0(rho; Fm)"), ("z", "Z(rho)")):
        value = getattr(h, f"rho_c_{key}")
        if math.isfinite(value):
            parts.append(f"{value:.3f} from the inflection of {what}")
        else:
            why = h.rho_c_notes.get(key, "no inflection found")
            parts.append(f"none from {what}: {why}")
    lines.append("rho_c: " + "; ".join(parts)
                 + " (one realization is noisy: forcetopo ensemble averages 20)")
    figures = shlex.quote(str(result.ensemble.resolve()))
    lines.append(f"next: forcetopo figures {figures} --out "
                 f"{shlex.quote(str((result.out / 'figures').resolve()))} "
                 "(PDFs too, and Fig. 3 from the same run; docs/figures.md)")
    return lines


def run(args: argparse.Namespace) -> int:
    """Run ``forcetopo demo``."""
    from ..demo import DEMO_PRESET, check_replaceable, demo_config, demo_out_dir, run_demo

    # bad input is a one-line error before anything is written
    config = demo_config(n=args.n, vc=args.vc, seed=args.seed)
    out = demo_out_dir(args.out)
    check_replaceable(out)
    earlier = (out / "ensemble").is_dir()
    print(f"forcetopo demo: compressing {config.n} {DEMO_PRESET} disks (rp={config.rp}, "
          f"kt=0, mu={config.mu}, e_n={config.e_n}) at vc={config.vc:g} to "
          f"rho={config.rho_max}, then measuring and drawing; the first run also compiles "
          "the kernels (cached afterwards)...", file=sys.stderr)
    kept = f"; the earlier demo's outputs in {out} are untouched" if earlier else ""
    try:
        result = run_demo(out, n=args.n, vc=args.vc, seed=args.seed,
                          progress=False if args.quiet else None)
    except KeyboardInterrupt:  # a second Ctrl-C, or one while drawing
        print(f"Interrupted{kept}. Continue with: {_command(args)}", file=sys.stderr)
        return 130
    if result.discarded:
        print(f"(discarded {result.discarded} in {result.ensemble})", file=sys.stderr)
    if result.status != "complete":
        print(f"Interrupted ({result.signal}); the run is checkpointed in {result.ensemble}"
              f"{kept}. Continue with: {_command(args)}", file=sys.stderr)
        return 143 if result.signal == "SIGTERM" else 130
    note = "resumed an interrupted run; " if result.resumed else ""
    note += "replaced the earlier demo's outputs; " if result.replaced else ""
    print(f"Done in {result.total_seconds:.0f} s ({note}simulation {result.sim_seconds:.0f} s, "
          f"measures {result.measures_seconds:.0f} s, figures {result.figure_seconds:.0f} s).",
          file=sys.stderr)
    for path in result.removed:
        print(f"(removed {path}: this demo could not draw it)", file=sys.stderr)
    print("\n".join(_lines(result)))
    return 0
