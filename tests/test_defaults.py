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


def _keyword_defaults(function) -> dict:
    import inspect

    return {name: p.default for name, p in inspect.signature(function).parameters.items()
            if p.default is not inspect.Parameter.empty}


def test_photo_library_defaults_are_the_modules():
    from forcetopo.photo import Optics
    from forcetopo.photo.solve.disk_fit import contact_list, fit_disk
    from forcetopo.photo.render.files import BITS, render_csv_files, render_run_file
    from forcetopo.photo.render.from_snapshot import TANGENTIAL_MODES, snapshot_scene
    from forcetopo.photo.solve.packing_fit import model_image, solve_packing
    from forcetopo.photo.render.stress import FIELDS

    optics = Optics(fsigma=100.0, m_per_px=1e-4)
    assert (optics.field, optics.gain, optics.offset, optics.blur, optics.noise, optics.gamma,
            optics.supersample) == (defaults.POLARISCOPE_FIELD, defaults.RENDER_GAIN,
                                    defaults.RENDER_OFFSET, defaults.OPTICS_BLUR,
                                    defaults.RENDER_NOISE, defaults.RENDER_GAMMA,
                                    defaults.RENDER_SUPERSAMPLE)
    assert (FIELDS, BITS, TANGENTIAL_MODES) == (defaults.POLARISCOPE_FIELDS, defaults.PNG_BITS,
                                               defaults.TANGENTIAL_MODES)
    assert _keyword_defaults(contact_list)["tolerance"] == defaults.SOLVE_CONTACT_TOLERANCE
    fit = _keyword_defaults(fit_disk)
    assert {k: fit[k] for k in ("field", "blur", "mask", "starts", "candidates",
                                "max_pixels")} == {
        "field": defaults.POLARISCOPE_FIELD, "blur": defaults.OPTICS_BLUR,
        "mask": defaults.FIT_MASK, "starts": defaults.FIT_STARTS,
        "candidates": defaults.FIT_CANDIDATES, "max_pixels": defaults.FIT_MAX_DISK_PIXELS}
    assert _keyword_defaults(solve_packing)["balance_weight"] == defaults.SOLVE_BALANCE_WEIGHT
    assert (_keyword_defaults(solve_packing)["packing_balance"]
            == defaults.SOLVE_PACKING_BALANCE)
    assert (_keyword_defaults(solve_packing)["hidden_friction"]
            == defaults.SOLVE_HIDDEN_FRICTION)
    for function in (solve_packing, model_image):
        kw = _keyword_defaults(function)
        assert (kw["field"], kw["blur"]) == (defaults.POLARISCOPE_FIELD, defaults.OPTICS_BLUR)
    scene = _keyword_defaults(snapshot_scene)
    assert (scene["px_per_diameter"], scene["diameter_m"], scene["tangential"]) == (
        defaults.RENDER_PX_PER_DIAMETER, defaults.RENDER_DIAMETER_M, defaults.TANGENTIAL)
    run = _keyword_defaults(render_run_file)
    assert (run["mean_order"], run["tangential"], run["bits"], run["index_base"]) == (
        defaults.RENDER_MEAN_ORDER, defaults.TANGENTIAL, defaults.RENDER_BITS,
        defaults.CENTERS_INDEX_BASE)
    csv = _keyword_defaults(render_csv_files)
    assert (csv["bits"], csv["index_base"]) == (defaults.RENDER_BITS,
                                                defaults.CENTERS_INDEX_BASE)


def test_import_library_defaults_are_the_modules():
    from forcetopo.importers import BOX_RULES, ImportOptions
    from forcetopo.importers.frames import FRICTIONS
    from forcetopo.measures import FRICTIONS as MEASURE_FRICTIONS

    opt = ImportOptions()
    assert (opt.box, opt.time_scale, opt.average, opt.friction, opt.z_tolerance) == (
        defaults.BOX_RULE, defaults.TIME_SCALE, defaults.AVERAGE, defaults.FRICTION,
        defaults.Z_TOLERANCE)
    assert BOX_RULES == defaults.BOX_RULES
    assert FRICTIONS == MEASURE_FRICTIONS == defaults.FRICTIONS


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
    (["render", "run.h5", "--out", "p"], {
        "px_per_diameter": defaults.RENDER_PX_PER_DIAMETER,
        "diameter_m": defaults.RENDER_DIAMETER_M, "mean_order": defaults.RENDER_MEAN_ORDER,
        "tangential": defaults.TANGENTIAL, "fsigma": defaults.RENDER_FSIGMA,
        "field": defaults.POLARISCOPE_FIELD, "gain": defaults.RENDER_GAIN,
        "offset": defaults.RENDER_OFFSET, "blur": defaults.OPTICS_BLUR,
        "noise": defaults.RENDER_NOISE, "seed": defaults.SEED, "gamma": defaults.RENDER_GAMMA,
        "supersample": defaults.RENDER_SUPERSAMPLE, "bits": defaults.RENDER_BITS,
        "centers_index_base": defaults.CENTERS_INDEX_BASE}),
    (["solve", "p.png", "--fsigma", "140", "--m-per-px", "1e-4"], {
        "contact_tolerance": None, "contacts_from": defaults.SOLVE_CONTACTS_FROM,
        "walls": defaults.SOLVE_WALLS, "channel": defaults.CHANNEL,
        "field": defaults.FIELD, "blur": defaults.SOLVE_BLUR, "mask": defaults.FIT_MASK,
        "fit_gain": defaults.SOLVE_FIT_GAIN, "fit_background": defaults.SOLVE_FIT_BACKGROUND,
        "contact_width": defaults.SOLVE_CONTACT_WIDTH,
        "starts": defaults.FIT_STARTS, "max_disk_pixels": defaults.FIT_MAX_DISK_PIXELS,
        "out": defaults.SOLVE_OUT, "sensitivity": defaults.SENSITIVITY,
        "max_pixels": defaults.MAX_PIXELS, "centers_index_base": defaults.CENTERS_INDEX_BASE,
        "balance_weight": defaults.SOLVE_BALANCE_WEIGHT,
        "packing_balance": defaults.SOLVE_PACKING_BALANCE,
        "hidden_friction": defaults.SOLVE_HIDDEN_FRICTION}),
    (["import", "table", "--particles", "p.csv", "--contacts", "c.csv", "--out", "r.h5"], {
        "box": defaults.BOX_RULE, "length_scale": defaults.LENGTH_SCALE,
        "force_scale": defaults.FORCE_SCALE, "time_scale": defaults.TIME_SCALE,
        "average": defaults.AVERAGE, "friction": defaults.FRICTION,
        "z_tolerance": defaults.Z_TOLERANCE}),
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
                          ("demo", f"(default {defaults.DEMO_N})"),
                          ("render", f"(default {defaults.RENDER_PX_PER_DIAMETER})"),
                          ("render", f"(default {defaults.RENDER_FSIGMA})"),
                          ("solve", f"(default: {defaults.FIT_MASK})"),
                          ("solve", f"(default: {defaults.PHOTO_CONTACT_TOLERANCE} with "
                                    f"--contacts-from photo, "
                                    f"{defaults.SOLVE_CONTACT_TOLERANCE} with geometry)"),
                          ("solve", f"(default: {defaults.SOLVE_WALLS})"),
                          ("solve", f"(default: {defaults.SOLVE_BALANCE_WEIGHT:g})"),
                          ("import lammps", f"(default {defaults.AVERAGE}: instantaneous)"),
                          ("import table", f"(default: {defaults.Z_TOLERANCE:g})")):
        with pytest.raises(SystemExit):
            build_parser().parse_args([*command.split(), "--help"])
        assert text in " ".join(capsys.readouterr().out.split()), (command, text)
