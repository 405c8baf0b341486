"""Sphinx configuration of the vrufeat documentation (``make docs``)."""

import importlib
import inspect
import os
import pkgutil
import sys
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

# The gallery runs inside this process: one thread per library (torch, OpenMP, BLAS),
# set before any of them is imported, so the examples' timings mean the same on a
# shared machine; VRUFEAT_DOCS_THREADS changes it.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, os.environ.get("VRUFEAT_DOCS_THREADS", "1"))

# Imported by name, after the path edit above.
_groups = importlib.import_module("api_groups")
NOT_API, SECTIONS = _groups.NOT_API, _groups.SECTIONS

project = "vrufeat"
author = "the vrufeat developers"
copyright = "2026, the vrufeat developers"
release = version = importlib.import_module("vrufeat").__dict__.get("__version__", "0.1.0")

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "examples", "generated/backreferences", "**.ipynb_checkpoints"]
nitpicky = True
default_role = "literal"
autosummary_generate = True
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"
# A method without its own docstring (torch's forward, say) is left out, not shown with the
# base class's docstring.
autodoc_inherit_docstrings = False
add_module_names = False

numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = True
# Words of numpydoc type descriptions that are not names of objects.
numpydoc_xref_ignore = {
    "of", "or", "and", "to", "the", "a", "an", "in", "optional", "default", "shape",
    "array-like", "array", "like", "iterable", "mapping", "sequence", "callable", "path",
    "file-like", "object", "function", "instance", "n", "k", "T", "H", "W", "F", "int8",
    "uint8", "float32", "float64", "int64", "bool_", "keys", "values", "each", "per",
    "one", "list-like", "str-like", "None", "non-negative", "positive", "estimator",
    "with", "self", "horizon", "width", "height", "length", "len", "ints", "transformer",
    "transformers", "splitter", "detector", "tracker", "interface", "exposing", "fitted",
    "file", "buffer", "dtype", "zeros", "empty", "pair", "that", "hashable", "stats",
    "tasks", "pose", "b", "h", "w", "m", "d", "B", "n_features", "n_frames", "n_classes",
    "ctypes", "tensor", "box_features", "scene_channels", "context_features", "n_ego",
    "floats", "collection",
}
# Fitted attributes named inside shapes, e.g. "ndarray of shape (n, n_frames_, k)": numpydoc
# writes ignored words as raw reST, where a trailing "_" would make a link, so these stay
# references and are marked here as names that have no page.
nitpick_ignore = [("py:obj", "n_frames_"), ("py:obj", "tasks_")]

# --- cross-references to other projects -----------------------------------------------
# This build runs offline (CI has no internet), and no installed package ships an
# intersphinx inventory (objects.inv), so links to Python, numpy, scikit-learn, torch,
# skorch, joblib, pandas and dask resolve only when VRUFEAT_DOCS_INTERSPHINX=1 lets
# Sphinx download the inventories. Offline, references to those projects' names are left
# as plain text instead of failing the nitpicky build (the patterns below); references to
# vrufeat's own names are always checked.
intersphinx_mapping = {}
if os.environ.get("VRUFEAT_DOCS_INTERSPHINX") == "1":
    intersphinx_mapping = {
        "python": ("https://docs.python.org/3", None),
        "numpy": ("https://numpy.org/doc/stable", None),
        "sklearn": ("https://scikit-learn.org/stable", None),
        "torch": ("https://docs.pytorch.org/docs/stable", None),
        "skorch": ("https://skorch.readthedocs.io/en/stable", None),
        "joblib": ("https://joblib.readthedocs.io/en/stable", None),
        "pandas": ("https://pandas.pydata.org/docs", None),
        "dask": ("https://docs.dask.org/en/stable", None),
        "distributed": ("https://distributed.dask.org/en/stable", None),
    }
_EXTERNAL = ("numpy", "np", "scipy", "sklearn", "torch", "skorch", "joblib", "pandas", "pd",
             "dask", "distributed", "onnx", "onnxruntime", "skops", "cv2", "mediapipe",
             "matplotlib", "pathlib", "os", "collections", "typing", "numbers", "io",
             "concurrent")
_BUILTINS = ("int", "float", "str", "bool", "bytes", "dict", "list", "tuple", "set",
             "frozenset", "object", "type", "slice", "range", "complex", "Ellipsis",
             "True", "False", "None", "NotImplemented", "Exception", "[A-Za-z]*Error",
             "[A-Za-z]*Warning", "KeyboardInterrupt", "StopIteration", "property")
_PROJECTS = "python|numpy|sklearn|torch|skorch|joblib|pandas|dask|distributed"
nitpick_ignore_regex = [
    (r"py:.*", rf"({'|'.join(_EXTERNAL)})(\..+)?"),
    (r"py:.*", rf"({'|'.join(_BUILTINS)})"),
    # numpydoc's own links to Python's and numpy's docs, written as intersphinx targets.
    (r"(py:.*|std:term|std:ref|std:label)", rf"({_PROJECTS}):.+"),
]

# --- HTML -----------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "vrufeat"
html_static_path = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 5,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version", "theme-version"],
}
html_sidebars = {"index": [], "auto_examples/index": []}
html_show_sourcelink = False

# --- gallery --------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": "/plot_",
    "doc_module": ("vrufeat", "estimators"),
    "backreferences_dir": "generated/backreferences",
    "within_subsection_order": "FileNameSortKey",
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "min_reported_time": 1,
    "show_memory": False,
    "plot_gallery": os.environ.get("VRUFEAT_DOCS_GALLERY", "True"),
}


# --- API reference, generated from the modules' public names -------------------------
def public_names(module_name):
    """The module's ``__all__``, or the public names defined in it where it has none."""
    module = importlib.import_module(module_name)
    if hasattr(module, "__all__"):
        return list(module.__all__)
    return [name for name, obj in vars(module).items()
            if not name.startswith("_") and getattr(obj, "__module__", None) == module_name
            and (inspect.isclass(obj) or inspect.isfunction(obj))]


def public_modules(package):
    """Every module of ``package`` whose dotted name has no part starting with ``_``."""
    root = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(root.__path__, prefix=package + "."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def write_api(path):
    """Write ``api.rst``: one section per data-flow stage, one table per module."""
    lines = [".. _api:", "", "API reference", "=" * 13, "",
             "Every public name of vrufeat, in the order data flows through it: tracks, "
             "windows, features, estimators, metrics, then the video front end, "
             "streaming, deployment and clusters.", ""]
    seen, listed = set(), set()
    for title, text, modules in SECTIONS:
        lines += [title, "-" * len(title), "", text, ""]
        for module_name in modules:
            listed.add(module_name)
            entries = []
            for name in public_names(module_name):
                obj = getattr(importlib.import_module(module_name), name)
                key = id(obj) if inspect.isclass(obj) or inspect.isfunction(obj) else None
                if key is not None and key in seen:
                    continue  # re-exported by a module listed earlier
                seen.add(key)
                entries.append(name)
            parent, _, last = module_name.rpartition(".")
            # vrufeat.video.render is a module and the function render it exports.
            shadowed = bool(parent) and last in public_names(parent)
            heading = f"``{module_name}``" if shadowed else f":mod:`{module_name}`"
            lines += [heading, "~" * len(heading), "",
                      f".. automodule:: {module_name}", "   :no-members:",
                      *(["   :no-index:"] if shadowed else []), "",
                      f".. currentmodule:: {module_name}", "",
                      ".. autosummary::", "   :toctree: generated/", "   :nosignatures:",
                      ""]
            lines += [f"   {name}" for name in entries] + [""]
    path.write_text("\n".join(lines))
    return [m for package in ("vrufeat", "estimators") for m in public_modules(package)
            if m not in listed and m not in NOT_API and _undocumented(m, seen)]


def _undocumented(module_name, seen):
    """Public classes and functions defined in a module and listed nowhere in api.rst."""
    module = importlib.import_module(module_name)
    return [name for name in public_names(module_name)
            if (inspect.isclass(obj := getattr(module, name)) or inspect.isfunction(obj))
            and obj.__module__ == module_name and id(obj) not in seen]


def _aliases():
    """Short names of vrufeat's documented objects, for numpydoc's type references."""
    aliases = {"SliceDict": "skorch.helper.SliceDict", "Path": "pathlib.Path",
               "DataFrame": "pandas.DataFrame", "ndarray": "numpy.ndarray",
               "Client": "distributed.Client", "Pipeline": "sklearn.pipeline.Pipeline",
               "Tensor": "torch.Tensor", "Module": "torch.nn.Module"}
    for _, _, modules in SECTIONS:
        for module_name in modules:
            for name in public_names(module_name):
                aliases.setdefault(name, f"{module_name}.{name}")
    return aliases


numpydoc_xref_aliases = _aliases()


# Written when this file is read, before Sphinx looks for source files.
_MISSING = write_api(HERE / "api.rst")


def _warn_missing(app):
    if _MISSING:
        from sphinx.util import logging

        logging.getLogger(__name__).warning(
            "public modules missing from docs/api_groups.py: %s", ", ".join(_MISSING))


def _skip_foreign(app, what, name, obj, skip, options):
    """Leave out members that scikit-learn adds to a class (the ``set_*_request`` methods)."""
    module = getattr(getattr(obj, "fget", obj), "__module__", None) or ""
    if module.split(".")[0] in ("sklearn", "skorch", "torch"):
        return True
    return None


def _data_docstring(app, what, name, obj, options, lines):
    """Give a re-exported constant its ``#:`` comment, not its type's docstring.

    autodoc reads a constant's ``#:`` comment from the module it is documented under;
    ``vrufeat.video.BLAZE_TO_COCO`` is defined (and commented) in a private submodule,
    ``vrufeat.datasets.LABELS`` in ``vrufeat.tasks``.
    """
    if what != "data":
        return
    from sphinx.errors import PycodeError
    from sphinx.pycode import ModuleAnalyzer

    package, _, attr = name.rpartition(".")
    if ("", attr) in ModuleAnalyzer.for_module(package).find_attr_docs():
        return  # commented where it is documented: autodoc has the comment
    comment = []
    top = package.split(".")[0]
    for module_name in sorted(m for m in list(sys.modules) if m.split(".")[0] == top):
        if getattr(sys.modules[module_name], attr, None) is not obj:
            continue
        # The module that defines it has the comment; the others import it.
        try:
            comment = ModuleAnalyzer.for_module(module_name).find_attr_docs().get(("", attr), [])
        except PycodeError:  # no source to read
            continue
        if comment:
            break
    lines[:] = list(comment)


def setup(app):
    # Before numpydoc (priority 500) rewrites the lines.
    app.connect("autodoc-process-docstring", _data_docstring, priority=100)
    app.connect("builder-inited", _warn_missing)
    app.connect("autodoc-skip-member", _skip_foreign)
