"""Reproduce the paper: the ensembles of a budget, the reduced data, the figures, the claims.

See ``docs/reproduction.md``.
"""

from __future__ import annotations

from .._lazy import lazy_names

#: Public name -> defining module.
_LAZY = {
    "Budget": "forcetopo.reproduce.plan",
    "BUDGETS": "forcetopo.reproduce.plan",
    "budget_by_name": "forcetopo.reproduce.plan",
    "plan_ensembles": "forcetopo.reproduce.plan",
    "PlannedEnsemble": "forcetopo.reproduce.plan",
    "ReproductionRun": "forcetopo.reproduce.run",
    "run_reproduction_ensembles": "forcetopo.reproduce.run",
    "expected_core_seconds": "forcetopo.reproduce.plan",
    "RhoCInterval": "forcetopo.reproduce.uncertainty",
    "RhoCUncertainty": "forcetopo.reproduce.uncertainty",
    "RhoCRow": "forcetopo.reproduce.uncertainty",
    "bootstrap_rho_c": "forcetopo.reproduce.uncertainty",
    "ensemble_rho_c_uncertainty": "forcetopo.reproduce.uncertainty",
    "reproduction_rho_c": "forcetopo.reproduce.uncertainty",
    "write_rho_c_csv": "forcetopo.reproduce.uncertainty",
    "read_rho_c_csv": "forcetopo.reproduce.uncertainty",
    "Claim": "forcetopo.reproduce.claims",
    "CLAIMS": "forcetopo.reproduce.claims",
    "evaluate_claims": "forcetopo.reproduce.claims",
    "claims_table": "forcetopo.reproduce.claims_markdown",
    "write_claims_json": "forcetopo.reproduce.claims_json",
    "read_claims_json": "forcetopo.reproduce.claims_json",
    "RHO_SHIFTS": "forcetopo.reproduce.rho_definition",
    "shifted_rho": "forcetopo.reproduce.rho_definition",
    "geometry_of": "forcetopo.reproduce.rho_definition",
    "ExportResult": "forcetopo.reproduce.export",
    "export_reproduction": "forcetopo.reproduce.export",
    "export_summary": "forcetopo.reproduce.export",
    "export_snapshots": "forcetopo.reproduce.export",
    "ReproduceOutcome": "forcetopo.reproduce.pipeline",
    "reproduce": "forcetopo.reproduce.pipeline",
    "redraw": "forcetopo.reproduce.pipeline",
    "check_inputs": "forcetopo.reproduce.pipeline",
    "ConvergenceBudget": "forcetopo.reproduce.convergence",
    "ConvergencePoint": "forcetopo.reproduce.convergence",
    "CONVERGENCE_BUDGETS": "forcetopo.reproduce.convergence",
    "convergence_points": "forcetopo.reproduce.convergence",
    "run_convergence_ensembles": "forcetopo.reproduce.convergence",
    "analyze_convergence": "forcetopo.reproduce.convergence",
    "export_convergence": "forcetopo.reproduce.convergence",
    "read_convergence": "forcetopo.reproduce.convergence_file",
    "reproduce_convergence": "forcetopo.reproduce.convergence",
    "paper_column": "forcetopo.reproduce.convergence_claims",
    "measured_column": "forcetopo.reproduce.claims_markdown",
    "AdditivityResult": "forcetopo.reproduce.additivity",
    "additivity_test": "forcetopo.reproduce.additivity",
    "additivity_table": "forcetopo.reproduce.additivity",
    "write_additivity": "forcetopo.reproduce.additivity",
}

__all__ = list(_LAZY)


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
