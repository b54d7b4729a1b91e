"""forcetopo: topology of force networks in compressed granular media.

Reproduces and extends Kondic et al., "Topology of force networks in compressed granular
media", EPL 97, 54001 (2012): a DEM of slowly compressed 2D disks (:mod:`forcetopo.simulate`),
force images from snapshots (:mod:`forcetopo.raster`) and from photoelastic photos
(:mod:`forcetopo.photo`), cubical homology of those images (:mod:`forcetopo.homology`), the
paper's measures (:mod:`forcetopo.measures`), ensembles of realizations
(:mod:`forcetopo.ensemble`), the paper's figures (:mod:`forcetopo.figures`), the whole
reproduction (:mod:`forcetopo.reproduce`) and the comparison of simulations with photoelastic
photos (:mod:`forcetopo.compare`).

The public API is importable from here (``forcetopo.SimulationConfig``, ``forcetopo.betti_curve``,
...; the simulation driver is ``forcetopo.simulate.simulate`` and the whole reproduction
``forcetopo.reproduce.reproduce``, as ``forcetopo.simulate`` and ``forcetopo.reproduce`` are their packages);
names are resolved lazily, so ``import forcetopo`` is quick and loads neither Numba, h5py,
OpenCV, matplotlib nor Dask until a name that needs them is used.
"""

from __future__ import annotations

__version__ = "0.1.0"

from . import errors  # noqa: E402
from ._lazy import lazy_names  # noqa: E402
from .importers.formats import IMPORT_FORMATS  # noqa: E402
from .errors import (  # noqa: E402
    ForcetopoError,
    FormatError,
    FormatVersionError,
    InputError,
    InputTypeError,
    SimulationError,
)

#: Public name -> module that defines it (resolved on first access).
_LAZY = {
    # simulation
    "Engine": "forcetopo.simulate",
    "SimulationConfig": "forcetopo.simulate",
    "PRESETS": "forcetopo.simulate",
    "build_config": "forcetopo.simulate",
    "load_toml": "forcetopo.simulate",
    "square_lattice": "forcetopo.simulate",
    "load_initial": "forcetopo.simulate",
    "resume_run": "forcetopo.simulate",
    "RunSummary": "forcetopo.simulate",
    "CornerCrushWarning": "forcetopo.simulate",
    # files
    "Snapshot": "forcetopo.io",
    "RunData": "forcetopo.io",
    "read_run": "forcetopo.io",
    "read_snapshot": "forcetopo.io",
    "iter_snapshots": "forcetopo.io",
    "verify_run_file": "forcetopo.io",
    # force images
    "ForceImage": "forcetopo.raster",
    "force_image": "forcetopo.raster",
    "snapshot_image": "forcetopo.raster",
    "periodic_contact_pairs": "forcetopo.raster",
    "paint_disks": "forcetopo.raster",
    "render_force_image": "forcetopo.raster",
    # photos
    "PhotoForceImage": "forcetopo.photo",
    "photo_force_image": "forcetopo.photo",
    "PhotoOptions": "forcetopo.photo",
    "photo_proxy": "forcetopo.photo",
    "read_image": "forcetopo.photo",
    "select_channel": "forcetopo.photo",
    "gradient_squared": "forcetopo.photo",
    "disk_g2": "forcetopo.photo",
    "photo_field": "forcetopo.photo",
    "clip_unloaded": "forcetopo.photo",
    "detect_disks": "forcetopo.photo",
    "read_centers": "forcetopo.photo",
    "match_disks": "forcetopo.photo",
    "Wall": "forcetopo.photo",
    "find_walls": "forcetopo.photo",
    "walls_from_pixels": "forcetopo.photo",
    "photo_contacts": "forcetopo.photo",
    "match_contacts": "forcetopo.photo",
    "find_disks": "forcetopo.photo",
    "step09_photo": "forcetopo.samples",
    "FoundDisks": "forcetopo.photo",
    "field_evidence": "forcetopo.photo",
    "draw_overlay": "forcetopo.photo",
    # homology
    "BettiCurve": "forcetopo.homology",
    "betti": "forcetopo.homology",
    "betti_curve": "forcetopo.homology",
    "PersistencePairs": "forcetopo.homology",
    "persistence_pairs": "forcetopo.homology",
    "TorusBetti": "forcetopo.homology",
    "torus_betti": "forcetopo.homology",
    "DEFAULT_MIN_HOLE_AREA": "forcetopo.homology",
    # ensembles
    "run_ensemble": "forcetopo.ensemble",
    "run_sweep": "forcetopo.ensemble",
    "run_ensembles": "forcetopo.ensemble",
    "EnsembleRequest": "forcetopo.ensemble",
    "sweep_configs": "forcetopo.ensemble",
    "read_summary": "forcetopo.ensemble",
    "EnsembleResult": "forcetopo.ensemble",
    "SweepResult": "forcetopo.ensemble",
    "EnsembleSummary": "forcetopo.ensemble",
    "EnsembleReduction": "forcetopo.ensemble",
    "reduce_ensemble": "forcetopo.ensemble",
    "realization_seeds": "forcetopo.ensemble",
    # measures
    "snapshot_measures": "forcetopo.measures",
    "MEASURE_KEYS": "forcetopo.measures",
    "DEFAULT_THRESHOLDS": "forcetopo.measures",
    "friction_of": "forcetopo.measures",
    "coordination": "forcetopo.measures",
    "snapshot_coordination": "forcetopo.measures",
    "Coordination": "forcetopo.measures",
    "force_pdf": "forcetopo.measures",
    "count_above": "forcetopo.measures",
    "network_curve": "forcetopo.measures",
    "snapshot_network": "forcetopo.measures",
    "contact_shifts": "forcetopo.measures",
    "NetworkCurve": "forcetopo.measures",
    "cluster_ratios": "forcetopo.measures",
    "radial_distribution": "forcetopo.measures",
    "snapshot_rdf": "forcetopo.measures",
    "spanning_fraction": "forcetopo.measures",
    "percolation_threshold": "forcetopo.measures",
    "maximizing_threshold": "forcetopo.measures",
    "inflection_point": "forcetopo.measures",
    "INFLECTION_SIGNIFICANCE": "forcetopo.measures",
    # figures
    "load_sources": "forcetopo.figures",
    "FigureSources": "forcetopo.figures",
    "EnsembleEntry": "forcetopo.figures",
    "MissingData": "forcetopo.figures",
    "draw_figures": "forcetopo.figures",
    "DrawResult": "forcetopo.figures",
    "figure_1": "forcetopo.figures",
    "figure_2": "forcetopo.figures",
    "figure_3": "forcetopo.figures",
    "figure_4": "forcetopo.figures",
    "figure_5": "forcetopo.figures",
    "figure_6": "forcetopo.figures",
    "figure_rho_c": "forcetopo.figures",
    # reproduction
    "redraw": "forcetopo.reproduce",
    "Budget": "forcetopo.reproduce",
    "BUDGETS": "forcetopo.reproduce",
    "plan_ensembles": "forcetopo.reproduce",
    "run_reproduction_ensembles": "forcetopo.reproduce",
    "export_reproduction": "forcetopo.reproduce",
    "reproduction_rho_c": "forcetopo.reproduce",
    "bootstrap_rho_c": "forcetopo.reproduce",
    "read_rho_c_csv": "forcetopo.reproduce",
    "evaluate_claims": "forcetopo.reproduce",
    "claims_table": "forcetopo.reproduce",
    "Claim": "forcetopo.reproduce",
    "CLAIMS": "forcetopo.reproduce",
    # reproduction: the convergence study (vc and N)
    "ConvergenceBudget": "forcetopo.reproduce",
    "CONVERGENCE_BUDGETS": "forcetopo.reproduce",
    "analyze_convergence": "forcetopo.reproduce",
    "read_convergence": "forcetopo.reproduce",
    "reproduce_convergence": "forcetopo.reproduce",
    # demo
    "run_demo": "forcetopo.demo",
    "DemoResult": "forcetopo.demo",
    "DemoHeadline": "forcetopo.demo",
    # simulation vs photos
    "read_simulated_curves": "forcetopo.compare",
    "SimulatedCurves": "forcetopo.compare",
    "compare_photo": "forcetopo.compare",
    "PhotoComparison": "forcetopo.compare",
    "photo_disks": "forcetopo.compare",
    "PhotoDisks": "forcetopo.compare",
    "disk_betti_curves": "forcetopo.compare",
    "PhotoCurves": "forcetopo.compare",
    "curve_distance": "forcetopo.compare",
    "distance_profile": "forcetopo.compare",
    "DistanceProfile": "forcetopo.compare",
    "best_match": "forcetopo.compare",
    "Match": "forcetopo.compare",
    "second_minimum": "forcetopo.compare",
    "match_warnings": "forcetopo.compare",
    "CompareWarning": "forcetopo.compare",
    # simulation vs photos, like for like: rendered as the photo, solved forces
    "AsPhotoOptions": "forcetopo.compare",
    "rendered_curves": "forcetopo.compare",
    "solved_disks": "forcetopo.compare",
    "solved_curves": "forcetopo.compare",
    # photoelastic forward model: stress, synthetic photos
    "disk_stress": "forcetopo.photo",
    "stress_difference": "forcetopo.photo",
    "fringe_intensity": "forcetopo.photo",
    "ContactForces": "forcetopo.photo",
    "Scene": "forcetopo.photo",
    "Optics": "forcetopo.photo",
    "RenderedPhoto": "forcetopo.photo",
    "render_photo": "forcetopo.photo",
    "snapshot_scene": "forcetopo.photo",
    "render_run_file": "forcetopo.photo",
    "render_csv_files": "forcetopo.photo",
    # photoelastic force solver
    "ContactList": "forcetopo.photo.solve.packing_fit",
    "contact_list": "forcetopo.photo.solve.packing_fit",
    "DiskFit": "forcetopo.photo.solve.packing_fit",
    "fit_disk": "forcetopo.photo.solve.packing_fit",
    "fit_disks": "forcetopo.photo.solve.packing_fit",
    "ForceSolution": "forcetopo.photo.solve.packing_fit",
    "solve_packing": "forcetopo.photo.solve.packing_fit",
    "calibrate_fsigma": "forcetopo.photo.solve.packing_fit",
    "SolveOptions": "forcetopo.photo.solve.from_photo",
    "PhotoSolution": "forcetopo.photo.solve.from_photo",
    "solve_photo": "forcetopo.photo.solve.from_photo",
    "write_solution": "forcetopo.photo.solve.from_photo",
    "read_contact_rows": "forcetopo.photo.solve.from_photo",
    "FitReport": "forcetopo.photo.solve.report",
    "fit_report": "forcetopo.photo.solve.report",
    "SolveWarning": "forcetopo.photo.solve.report",
    "FringeSignal": "forcetopo.photo.solve.fringe_signal",
    "fringe_signal": "forcetopo.photo.solve.fringe_signal",
    # other simulators' output as run files
    **{fmt.function: "forcetopo.importers" for fmt in IMPORT_FORMATS},
    "ImportOptions": "forcetopo.importers",
    "ImportResult": "forcetopo.importers",
    "read_lammps_script": "forcetopo.importers",
    "parse_walls": "forcetopo.importers",
    "read_provenance": "forcetopo.io",
    # persistence diagrams of snapshots, their distances and measures
    "digital_pairs": "forcetopo.homology",
    "InteractionComplex": "forcetopo.homology",
    "interaction_complex": "forcetopo.homology",
    "snapshot_interaction_complex": "forcetopo.homology",
    "interaction_pairs": "forcetopo.homology",
    "lifetimes": "forcetopo.homology",
    "total_persistence": "forcetopo.homology",
    "count_persistent": "forcetopo.homology",
    "bottleneck_distance": "forcetopo.homology",
    "wasserstein_distance": "forcetopo.homology",
    "diagram_distance": "forcetopo.homology",
    "snapshot_diagrams": "forcetopo.measures",
    "SnapshotDiagrams": "forcetopo.measures",
    "CompressionDiagrams": "forcetopo.measures",
    "persistence_measures": "forcetopo.measures",
    "PERSISTENCE_KEYS": "forcetopo.measures",
    # the G^2 proxy calibrated against rendered packings of known forces
    "ProxyCalibration": "forcetopo.photo.render.proxy_calibration",
    "proxy_calibration": "forcetopo.photo.render.proxy_calibration",
    "render_calibration_photos": "forcetopo.photo.render.proxy_calibration",
}

__all__ = [
    "__version__",
    "errors",
    "ForcetopoError",
    "FormatError",
    "FormatVersionError",
    "InputError",
    "InputTypeError",
    "SimulationError",
    *_LAZY,
]


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
