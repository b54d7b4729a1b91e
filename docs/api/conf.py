"""Sphinx configuration of forcetopo's API reference (``docs/api/README.md``).

Built from the docstrings with autodoc and numpydoc:
``python -m sphinx -W -b html docs/api docs/api/_build``.
"""

import os
import sys

# the checkout's package, not an installed copy, is documented
sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

project = "forcetopo"
author = "forcetopo contributors"
copyright = "forcetopo contributors, BSD-3-Clause"

extensions = ["sphinx.ext.autodoc", "numpydoc"]

# one page per public package, its public names (``__all__``) in source order
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"              # the numpydoc Parameters sections carry the types
add_module_names = False
numpydoc_show_class_members = False     # members are listed by autodoc, not as stub tables
numpydoc_class_members_toctree = False

exclude_patterns = ["_build", "README.md"]
html_theme = "alabaster"
html_title = "forcetopo API reference"
