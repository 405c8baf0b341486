"""Doctest collection: a module that needs an optional extra is skipped where it is missing."""

import importlib.util

#: Modules that import an optional dependency at their top, by that dependency.
_NEEDS = {"vrufeat/_scene_numba.py": "numba"}

collect_ignore = [path for path, module in _NEEDS.items()
                  if importlib.util.find_spec(module) is None]
