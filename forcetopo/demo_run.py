"""Former home of the demo pipeline, kept so that ``forcetopo.demo_run`` still imports: the
code is in :mod:`forcetopo.demo` (``forcetopo.run_demo`` is the same function)."""

import warnings

from .demo import *  # noqa: F401,F403
from .demo import __all__  # noqa: F401

warnings.warn("forcetopo.demo_run is deprecated; import from forcetopo.demo (or forcetopo)",
              DeprecationWarning, stacklevel=2)
