"""benchmarks/dem_profile.py patches a copy of the engine's step loop by exact text: the
patch must still apply to this tree's engine, and the patched kernels must be valid Python
that times every part it reports."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("dem_profile",
                                              ROOT / "benchmarks" / "dem_profile.py")
dp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dp)


def test_instrumented_copy_applies_to_this_engine(tmp_path):
    dest = dp.instrumented_copy(ROOT, tmp_path)
    kernels = (dest / "forcetopo" / "simulate" / "_kernels.py").read_text()
    engine = (dest / "forcetopo" / "simulate" / "engine.py").read_text()
    ast.parse(kernels)
    ast.parse(engine)
    loop = kernels[kernels.index("def run_steps("):kernels.index("def thread_steps(")]
    # every part reported, the whole step and the per-step counts are written in the loop
    for slot in list(dp.PARTS) + [dp.WHOLE, dp.NEAR_STEP, dp.CONTACTS, dp.NEAR]:
        assert f"R[{slot}]" in loop, slot
    # and those of a dense step and of the rebuild
    for slot in list(dp.DENSE_PARTS) + [dp.DENSE_STEP, dp.ENTRIES, dp.REBUILD]:
        assert f"R[{slot}]" in loop, slot
    # the dense step written out in the loop calls the kernels forces_dense calls
    dense = loop[loop.index("if not compact:"):loop.index("radii_ready = True")]
    for kernel in ("_gather_all(", "_pair_math_all(", "_scatter_all("):
        assert kernel in dense, kernel
    # the original tree is untouched
    assert "_cycles" not in (ROOT / "forcetopo" / "simulate" / "_kernels.py").read_text()
    assert "FORCETOPO_PROFILE_STEPS" in engine
