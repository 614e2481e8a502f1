"""Sphinx configuration: the guide (the README), the results pages, the notebooks rendered and the API
reference from the numpydoc docstrings.

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (``pip install -e ".[docs]"``).
"""

import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import ngslimb  # noqa: E402

project = "ngslimb"
author = "the ngslimb developers"
release = version = ngslimb.__version__
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "numpydoc", "myst_nb"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build"]
autosummary_generate = True
autodoc_default_options = {"members": True, "undoc-members": False}
numpydoc_show_class_members = False
numpydoc_validation_checks = set()
# The notebooks are committed without outputs; the test suite executes them.
nb_execution_mode = "off"
html_theme = "alabaster"
suppress_warnings = ["myst.header"]
# Links to a heading (#fields) in the guide and the results pages.
myst_heading_anchors = 3

# The notebooks live beside the examples; the docs render copies of them.
_nb = HERE / "notebooks"
_nb.mkdir(exist_ok=True)
for src in sorted((HERE.parent / "examples" / "notebooks").glob("*.ipynb")):
    shutil.copy(src, _nb / src.name)


def _escape_bars(app, what, name, obj, options, lines):
    """|x| in the docstrings is an absolute value, not a reStructuredText substitution: escape the bars
    (outside ``literal`` text, where a backslash would show)."""
    import re

    for k, line in enumerate(lines):
        parts = re.split(r"(``.*?``)", line)
        lines[k] = "".join(p if p.startswith("``") else p.replace("|", r"\|") for p in parts)


_documenting = {"module": None}


def _note_module(app, what, name, obj, options, lines):
    """Remember which module's page autodoc is writing (its docstring comes before its members)."""
    if what == "module":
        _documenting["module"] = name


def _skip_reexported_classes(app, what, name, obj, skip, options):
    """A subpackage's page leaves out the classes it re-exports from its modules: each is documented on its
    own module's page and, where the façade re-exports it, on ``ngslimb``'s (two aliases of one class, as
    ``ngslimb.Scene`` and ``ngslimb.scene.Scene``, would be a duplicate object description)."""
    module = _documenting["module"]
    if what == "module" and module not in (None, "ngslimb") and isinstance(obj, type) \
            and getattr(obj, "__module__", module) != module:
        return True
    return None


def setup(app):
    app.connect("autodoc-process-docstring", _note_module, priority=10)
    app.connect("autodoc-process-docstring", _escape_bars, priority=100)
    app.connect("autodoc-skip-member", _skip_reexported_classes)
