"""The demo behind ``forcetopo demo``: one small compression, its analysis and two figures
(:func:`run_demo`; ``docs/demo.md``)."""

from .pipeline import (
    DEMO_FIGURES,
    DEMO_N,
    DEMO_PRESET,
    DEMO_VC,
    FM_RHO,
    DemoHeadline,
    DemoResult,
    check_replaceable,
    demo_config,
    demo_headline,
    demo_out_dir,
    run_demo,
)

__all__ = ["DEMO_N", "DEMO_VC", "DEMO_PRESET", "DEMO_FIGURES", "FM_RHO", "DemoHeadline",
           "DemoResult", "check_replaceable", "demo_config", "demo_headline", "demo_out_dir",
           "run_demo"]
