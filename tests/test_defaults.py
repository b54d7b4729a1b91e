"""forcetopo.defaults: every default declared once, the same in the library and in --help."""

import dataclasses

import numpy as np
import pytest

from forcetopo import defaults
from forcetopo.cli import build_parser
from forcetopo.grids import parse_grid


def test_simulation_config_defaults_are_the_modules():
    from forcetopo.simulate.config import SimulationConfig

    fields = {f.name: f.default for f in dataclasses.fields(SimulationConfig)}
    assert fields == defaults.SIMULATION
    assert SimulationConfig().to_dict() == defaults.SIMULATION


def test_library_constants_are_the_modules():
    from forcetopo.demo import DEMO_N, DEMO_PRESET, DEMO_VC
    from forcetopo.figures._style import FORMATS
    from forcetopo.homology import DEFAULT_MIN_HOLE_AREA, min_hole_area_for
    from forcetopo.homology.curves import PORE_AREA_FRACTION
    from forcetopo.measures import DEFAULT_FORCE_BINS, DEFAULT_R_BINS, DEFAULT_THRESHOLDS
    from forcetopo.reproduce.uncertainty import DEFAULT_RESAMPLES
    from forcetopo.simulate.model import KN_DEFAULT, MU_DEFAULT
    from forcetopo.simulate.run import FLUSH_SECONDS

    assert (KN_DEFAULT, MU_DEFAULT, FLUSH_SECONDS) == (defaults.KN, defaults.MU,
                                                      defaults.FLUSH_SECONDS)
    assert (DEMO_N, DEMO_VC, DEMO_PRESET) == (defaults.DEMO_N, defaults.DEMO_VC,
                                              defaults.DEMO_PRESET)
    assert DEFAULT_RESAMPLES == defaults.RESAMPLES
    assert ",".join(FORMATS) == defaults.FIGURE_FORMATS
    assert PORE_AREA_FRACTION == defaults.PORE_AREA_FRACTION
    assert DEFAULT_MIN_HOLE_AREA == defaults.MIN_HOLE_AREA == min_hole_area_for(
        defaults.RESOLUTION)
    for array, text in ((DEFAULT_THRESHOLDS, defaults.THRESHOLDS),
                        (DEFAULT_FORCE_BINS, defaults.FORCE_BINS),
                        (DEFAULT_R_BINS, defaults.R_BINS)):
        assert np.array_equal(array, parse_grid(text))


@pytest.mark.parametrize("argv,expected", [
    (["simulate", "--out", "x.h5"], {"flush_seconds": defaults.FLUSH_SECONDS,
                                     "threads": defaults.THREADS}),
    (["ensemble", "--out", "e"], {"realizations": defaults.REALIZATIONS, "seed": defaults.SEED,
                                  "retries": defaults.RETRIES,
                                  "resolution": defaults.RESOLUTION,
                                  "flush_seconds": defaults.FLUSH_SECONDS}),
    (["demo"], {"out": defaults.DEMO_OUT, "n": defaults.DEMO_N, "vc": defaults.DEMO_VC,
                "seed": defaults.SEED}),
    (["figures", "d", "--out", "f"], {"format": defaults.FIGURE_FORMATS}),
    (["reproduce"], {"seed": defaults.SEED, "resamples": defaults.RESAMPLES}),
])
def test_command_defaults_are_the_modules(argv, expected):
    args = build_parser().parse_args(argv)
    assert {k: getattr(args, k) for k in expected} == expected


def test_help_shows_the_modules_values(capsys):
    from forcetopo.cli.simulate import FIELD_HELP

    assert "(default 2000)" in FIELD_HELP["n"] and "(default 2.5e-5)" in FIELD_HELP["vc"]
    for command, text in (("ensemble", f"(default {defaults.THRESHOLDS})"),
                          ("ensemble", f"(default {defaults.REALIZATIONS}, as in the paper)"),
                          ("reproduce", f"(default {defaults.RESAMPLES})"),
                          ("demo", f"(default {defaults.DEMO_N})")):
        with pytest.raises(SystemExit):
            build_parser().parse_args([command, "--help"])
        assert text in " ".join(capsys.readouterr().out.split()), (command, text)
