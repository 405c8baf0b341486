"""Models trained once and shipped inside the package, each with its model card.

``load(name)`` gives one fitted model, ``card(name)`` what it was trained on
and how well it does, and :class:`PretrainedModels` all of them as one
model that :class:`~vrufeat.stream.StreamPredictor` and
:class:`~vrufeat.video.VideoPredictor` run (``python -m vrufeat predict``
without a model file uses it).

Why here and not in ``vrufeat``: the shipped files are pickles of this
package's estimators (``BoxTrajectoryRegressor``, ``GaitClassifier``, ...),
and ``vrufeat`` never imports ``estimators``. The command line finds the
shipped set the way it finds estimators by name, through an entry point
(group ``vrufeat.pretrained``, name ``default``, declared in setup.cfg), so
``vrufeat`` still names no package of models. The files are written by
``python -m benchmarks.build_pretrained`` (from a source checkout, with
JAAD's annotations): never edit them or their cards by hand.

A pickled scikit-learn / skorch model belongs to the versions that wrote
it; each card records them, and :func:`load` warns (naming the file and the
rebuild command) when the installed scikit-learn, skorch, torch or numpy
differ in their major or minor version, and raises a ``ValueError`` saying
the same where the file does not load at all.
"""

import json
import warnings
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import joblib
import numpy as np
from sklearn.base import BaseEstimator

__all__ = ["PretrainedModels", "available", "card", "installed_versions", "load",
           "load_default"]

#: Where the model files and their cards live (package data).
MODELS_DIR = Path(__file__).resolve().parent
#: How to write them again.
REBUILD = "python -m benchmarks.build_pretrained (from a source checkout of vrufeat)"
#: The libraries whose versions a pickle depends on (distribution names).
VERSIONED = ("scikit-learn", "skorch", "torch", "numpy")
#: The time axis of a window's entries; the others (fps, image_size) are per window.
_TIMED = ("box", "pose", "context", "scene")


def available():
    """Names of the shipped models (one card each), sorted.

    Examples
    --------
    >>> from estimators.pretrained import available
    >>> available()
    ['attention_orientation', 'crossing', 'gait', 'trajectory']
    """
    return sorted(p.stem for p in MODELS_DIR.glob("*.json"))


def card(name):
    """The model card of ``name``: a dict (training data, protocol, domain, figures, ...).

    Keys: ``name``, ``file``, ``sha256``, ``size_bytes``, ``tasks``,
    ``inputs``, ``estimator``, ``training_data``, ``protocol``,
    ``obs_len``, ``horizon``, ``fps``, ``image_size``, ``figures`` (the
    build's measurements of this model and of its baselines),
    ``licence``, ``versions``, ``random_state``, ``built_by``.

    Examples
    --------
    >>> from estimators.pretrained import card
    >>> c = card("trajectory")
    >>> c["fps"], c["image_size"], c["tasks"]
    (30.0, [1920, 1080], ['trajectory'])
    """
    path = MODELS_DIR / f"{name}.json"
    if not path.is_file():
        raise ValueError(f"no pretrained model {name!r}; shipped: {', '.join(available())}")
    return json.loads(path.read_text())


def installed_versions():
    """``{distribution: version}`` of the libraries in ``VERSIONED`` installed here."""
    out = {}
    for dist in VERSIONED:
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = None
    return out


def _minor(v):
    return None if v is None else tuple(v.split("+")[0].split(".")[:2])


def load(name):
    """The fitted model ``name`` (see :func:`available`), as its card describes it.

    Warns (``UserWarning``) when the installed scikit-learn, skorch, torch or
    numpy differ from those that wrote the file in their major or minor
    version; raises ``ValueError`` naming the file when it does not load.

    Examples
    --------
    >>> from estimators.pretrained import load
    >>> model = load("crossing")
    >>> model.fps_ if not hasattr(model, "steps") else model.steps[0][1].fps_
    30.0
    """
    info = card(name)
    path = MODELS_DIR / info["file"]
    built, here = info["versions"], installed_versions()
    differ = [f"{d} {built.get(d)} (installed: {here[d]})" for d in VERSIONED
              if _minor(built.get(d)) != _minor(here[d])]
    with warnings.catch_warnings():
        # scikit-learn's own InconsistentVersionWarning says less than the message below.
        warnings.simplefilter("ignore")
        try:
            model = joblib.load(path)
        # A pickle of other library versions (or a damaged file) fails with any of
        # many exception types (AttributeError, ModuleNotFoundError, EOFError, ...).
        except Exception as exc:
            raise ValueError(f"the pretrained model file {path} does not load "
                             f"({type(exc).__name__}: {exc}); it was built with "
                             f"{', '.join(f'{d} {built.get(d)}' for d in VERSIONED)}: "
                             f"rebuild it with {REBUILD}") from None
    if differ:
        warnings.warn(f"the pretrained model file {path} was built with "
                      f"{'; '.join(differ)}: its answers may differ from its card; "
                      f"rebuild it with {REBUILD}", UserWarning, stacklevel=2)
    return model


def _classes(model, info):
    """The class labels of each classification task of a member (none for a path model)."""
    n_tasks = len([t for t in info["tasks"] if t != "trajectory"])
    if not n_tasks:
        return []
    last = model.steps[-1][1] if hasattr(model, "steps") else model
    classes = last.classes_
    return [classes] if n_tasks == 1 and not isinstance(classes, (list, tuple)) \
        else list(classes)


def _crop(X, n_frames):
    """The last ``n_frames`` of every timed entry of windows ``X``."""
    return type(X)(**{k: (v[:, -n_frames:] if k in _TIMED else v) for k, v in X.items()})


class PretrainedModels(BaseEstimator):
    """The shipped models as one model: every task, and the path, from one window.

    ``fit`` loads the shipped files (it learns nothing from ``X`` and ``y``,
    which it ignores). Each member reads the last ``obs_len`` frames of the
    window it is given (its own observation length), so the window is as long
    as the longest member's; all members share one frame rate and image size
    (``fps_``, ``image_size_``), to which
    :class:`~vrufeat.stream.StreamPredictor` converts a video.

    Parameters
    ----------
    names : tuple of str, default=None
        The shipped models to use (:func:`available`); None: all of them, less
        those reading pose when ``pose`` is False.
    pose : bool, default=True
        Whether windows carry pose (``X["pose"]``): without it, the models
        that need pose are left out.

    Attributes
    ----------
    models_ : dict of str to estimator
        The loaded members by name.
    tasks_ : tuple of str
        The classification outputs of ``predict_proba``, in order.
    classes_ : list of ndarray
        The class labels of each task of ``tasks_``.
    obs_len_ : int
        Frames per window: the longest member's.
    horizon_ : int
        Frames of the predicted path (0 without the trajectory model).
    fps_, image_size_ : float, tuple of int
        The members' frame rate and image size.

    Examples
    --------
    >>> from estimators.pretrained import PretrainedModels
    >>> models = PretrainedModels(pose=False).fit()
    >>> models.tasks_, models.obs_len_, models.horizon_, models.fps_
    (('crossing',), 16, 45, 30.0)
    """

    def __init__(self, names=None, pose=True):
        self.names = names
        self.pose = pose

    def fit(self, X=None, y=None):
        """Load the shipped models (``X`` and ``y`` are ignored). Returns self."""
        shipped = {n: card(n) for n in available()}
        chosen = list(self.names) if self.names is not None else [
            n for n, c in shipped.items() if self.pose or "pose" not in c["inputs"]]
        unknown = sorted(set(chosen) - set(shipped))
        if unknown or not chosen:
            raise ValueError(f"unknown pretrained models {unknown or chosen}; shipped: "
                             f"{', '.join(shipped)}")
        cards = {n: shipped[n] for n in chosen}
        if not self.pose and any("pose" in c["inputs"] for c in cards.values()):
            raise ValueError("pose=False, but some of the chosen models read pose")
        domains = {(c["fps"], tuple(c["image_size"])) for c in cards.values()}
        if len(domains) > 1:
            raise ValueError(f"the chosen models were trained at different frame rates or "
                             f"image sizes {sorted(domains)}: stream them separately")
        self.models_ = {n: load(n) for n in chosen}
        self.cards_ = cards
        self.tasks_ = tuple(t for c in cards.values() for t in c["tasks"] if t != "trajectory")
        self.classes_ = [k for n, m in self.models_.items() for k in _classes(m, cards[n])]
        self.obs_len_ = max(c["obs_len"] for c in cards.values())
        paths = [n for n, c in cards.items() if "trajectory" in c["tasks"]]
        if len(paths) > 1:
            raise ValueError(f"more than one trajectory model chosen: {paths}")
        self._path = paths[0] if paths else None
        self.horizon_ = cards[self._path]["horizon"] if paths else 0
        (fps, size), = domains
        self.fps_, self.image_size_ = float(fps), tuple(size)
        return self

    def predict_proba(self, X):
        """Class probabilities: a list with one ``(n, n_classes)`` array per task of ``tasks_``."""
        out = []
        for name, model in self.models_.items():
            tasks = [t for t in self.cards_[name]["tasks"] if t != "trajectory"]
            if not tasks:
                continue
            proba = model.predict_proba(_crop(X, self.cards_[name]["obs_len"]))
            out += list(proba) if isinstance(proba, list) else [proba]
        return out

    def predict_trajectory(self, X):
        """Future boxes ``(n, horizon_, 4)`` in pixels of ``X`` (the trajectory model's)."""
        if self._path is None:
            raise ValueError("no trajectory model among the chosen pretrained models")
        return np.asarray(self.models_[self._path].predict_trajectory(
            _crop(X, self.cards_[self._path]["obs_len"])))


def load_default(pose=True):
    """Every shipped model as one fitted :class:`PretrainedModels` (the command line's default).

    Examples
    --------
    >>> from estimators.pretrained import load_default
    >>> load_default(pose=True).tasks_
    ('attention', 'orientation', 'crossing', 'gait')
    """
    return PretrainedModels(pose=pose).fit()
