"""What the benchmark scripts share: timing a call, and a figure written as a PNG.

Import it from a script run as ``python benchmarks/NAME.py`` (its folder is on ``sys.path``).
"""

from __future__ import annotations

import contextlib
import time


def call_times(fn, repeat: int):
    """Call ``fn()`` ``repeat`` times; return the wall-clock seconds of each call and the last
    call's result."""
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return times, out


@contextlib.contextmanager
def png_figure(path, *subplots, **figure):
    """``with png_figure(path, rows, cols, figsize=...) as (fig, ax)``: a matplotlib figure
    (Agg backend, :func:`matplotlib.pyplot.subplots`) that is laid out tightly and written to
    ``path`` as a 72-dpi PNG (atomically) on leaving, then closed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from forcetopo.figures._style import save_figure

    fig, ax = plt.subplots(*subplots, **figure)
    try:
        yield fig, ax
        fig.tight_layout()
        save_figure(fig, path.parent, path.stem, ("png",), dpi=72)  # atomically
    finally:
        plt.close(fig)
