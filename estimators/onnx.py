"""Export a fitted VRUNetEstimator's network to ONNX and predict with onnxruntime."""

import json
import warnings
from pathlib import Path

import numpy as np
import torch
from sklearn.utils.validation import check_is_fitted

from .vrunet import VRUNetEstimator

#: Learned attributes that input preparation and post-processing read (stored in the file).
_STATE = ("box_mean_", "box_std_", "classes_", "context_categories_", "horizon_",
          "input_shapes_", "modalities_", "obs_len_", "pose_mean_", "pose_std_", "tasks_",
          "traj_scale_")
_INPUTS = ("box", "pose", "scene", "context")
_METADATA_KEY = "vrufeat.VRUNetEstimator"


class _Graph(torch.nn.Module):
    """The VRUNet module with positional inputs (one mean scene mask per window)."""

    def __init__(self, module, names):
        super().__init__()
        self.module = module
        self.names = names

    def forward(self, *inputs):
        return self.module(**dict(zip(self.names, inputs)))


def export_onnx(estimator, path, opset=17):
    """Write the network of a fitted ``VRUNetEstimator`` to an ONNX file.

    The file holds the network and, as metadata, the estimator's parameters
    and the statistics its input preparation uses, so that
    :class:`OnnxVRUNet` predicts from it alone on the same ``X``. Input
    preparation (box normalisation, keypoint scaling, mean scene masks,
    context one-hot codes) stays in Python; the graph takes the prepared
    ``box``, ``pose``, ``scene`` (one mean mask per window) and ``context``
    of the estimator's modalities, any number of windows.

    Parameters
    ----------
    estimator : VRUNetEstimator
        A fitted estimator with ``inference_dtype="float32"``.
    path : str or Path
        Output ``.onnx`` file.
    opset : int, default=17
        ONNX opset version.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    TypeError
        If ``estimator`` is not a VRUNetEstimator.
    ValueError
        For a configuration the export does not support (bfloat16 inference).

    Examples
    --------
    >>> import os, tempfile, pytest
    >>> _ = pytest.importorskip("onnxruntime")
    >>> from vrufeat.datasets import make_pedestrians
    >>> from vrufeat.windows import SlidingWindow
    >>> from estimators import VRUNetEstimator
    >>> from estimators.onnx import OnnxVRUNet
    >>> ws = SlidingWindow(8, 4, stride=8).transform(make_pedestrians(3, random_state=0))
    >>> net = VRUNetEstimator(modalities=("pose", "box"), filters=4, hidden=4, head_hidden=4,
    ...                       max_epochs=1, random_state=0).fit(ws.X, ws.y)
    >>> path = net.export_onnx(os.path.join(tempfile.mkdtemp(), "vrunet.onnx"))
    >>> runner = OnnxVRUNet(path)
    >>> bool(abs(runner.predict_trajectory(ws.X) - net.predict_trajectory(ws.X)).max() < 1e-3)
    True
    """
    if not isinstance(estimator, VRUNetEstimator):
        raise TypeError(f"export_onnx takes a VRUNetEstimator, got {type(estimator).__name__}")
    check_is_fitted(estimator, "net_")
    if estimator.inference_dtype != "float32":
        raise ValueError(f"ONNX export supports inference_dtype='float32' only, this "
                         f"estimator has {estimator.inference_dtype!r}; set it with "
                         "set_params(inference_dtype='float32') before exporting")
    onnx = _require("onnx")
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"folder of the ONNX file does not exist: {path.parent}")
    names = [m for m in _INPUTS if m in estimator.modalities_]
    if estimator.horizon_:
        names.append("traj_scale")
    example = _example_inputs(estimator, names)
    module = estimator.net_.module_
    graph = _Graph(module, names).to("cpu").eval()
    outputs = [f"logits_{t}" for t in estimator.tasks_] + ["offsets"]
    with warnings.catch_warnings():
        # The TorchScript exporter warns that LSTMs are exported for a fixed batch
        # layout; the batch axis is declared dynamic below.
        warnings.simplefilter("ignore")
        # dynamo=False: the TorchScript exporter, which needs no onnxscript.
        torch.onnx.export(graph, tuple(example), str(path), input_names=names,
                          output_names=outputs, opset_version=opset, dynamo=False,
                          dynamic_axes={n: {0: "windows"} for n in names + outputs})
    module.to(estimator.device)
    model = onnx.load(str(path))
    entry = model.metadata_props.add()
    entry.key = _METADATA_KEY
    entry.value = json.dumps({"params": _encode(estimator.get_params()),
                              "state": _encode({k: getattr(estimator, k) for k in _STATE
                                               if hasattr(estimator, k)}),
                              "inputs": names})
    onnx.save(model, str(path))
    return path


def _example_inputs(estimator, names):
    """Zero inputs of two windows, shaped as the fitted module takes them."""
    module, T = estimator.net_.module_, estimator.obs_len_
    shapes = {"box": (2, T, len(estimator.box_mean_)), "pose": (2, T, 17, 3),
              "traj_scale": (2,)}
    if "scene" in names:
        conv = next(m for m in module.encoders["scene"].modules()
                    if isinstance(m, torch.nn.Conv2d))
        shapes["scene"] = (2, conv.in_channels, *estimator.scene_size)
    if "context" in names:
        shapes["context"] = (2, T, module.encoders["context"].input_size)
    return [torch.zeros(shapes[n]) for n in names]


class _OnnxNet:
    """Stands in for the estimator's skorch net: ``forward`` runs the ONNX session."""

    #: onnxruntime runs here on its CPU provider.
    device = "cpu"

    def __init__(self, session, names):
        self.session = session
        self.names = names

    def forward(self, X, training=False, device="cpu"):
        feeds = {}
        for name in self.names:
            if name == "scene":
                feeds[name] = np.asarray(X["scene_table"], np.float32)[X["scene_id"]]
            else:
                feeds[name] = np.asarray(X[name], np.float32)
        return tuple(torch.from_numpy(o) for o in self.session.run(None, feeds))


class OnnxVRUNet:
    """Predict with a VRUNet network exported by :func:`export_onnx`, on onnxruntime.

    Offers the estimator's ``predict_all``, ``predict_proba``, ``predict``
    and ``predict_trajectory`` on the same ``X`` (a ``WindowSet.X``), with the
    same input preparation; only the network runs in onnxruntime.

    Parameters
    ----------
    path : str or Path
        An ONNX file written by :func:`export_onnx`.
    n_threads : int, default=None
        onnxruntime's intra-op threads (None: its default).

    Attributes
    ----------
    estimator_ : VRUNetEstimator
        The estimator rebuilt from the file's metadata, its network replaced by
        the ONNX session.
    tasks_, classes_, horizon_, obs_len_
        As on the exported estimator.

    Examples
    --------
    See :func:`export_onnx`.
    """

    def __init__(self, path, n_threads=None):
        ort = _require("onnxruntime")
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"ONNX file not found: {path}")
        options = ort.SessionOptions()
        if n_threads is not None:
            options.intra_op_num_threads = int(n_threads)
        session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        meta = session.get_modelmeta().custom_metadata_map.get(_METADATA_KEY)
        if meta is None:
            raise ValueError(f"{path} was not written by estimators.onnx.export_onnx "
                             f"(no {_METADATA_KEY!r} metadata)")
        meta = json.loads(meta)
        estimator = VRUNetEstimator(**_decode(meta["params"]))
        for key, value in _decode(meta["state"]).items():
            setattr(estimator, key, value)
        estimator.net_ = _OnnxNet(session, meta["inputs"])
        self.path = path
        self.n_threads = n_threads
        self.estimator_ = estimator

    def __getattr__(self, name):
        if name in ("tasks_", "classes_", "horizon_", "obs_len_"):
            return getattr(self.__dict__["estimator_"], name)
        raise AttributeError(name)

    def predict_all(self, X, smooth=None):
        """Every output of one run; see ``VRUNetEstimator.predict_all``."""
        return self.estimator_.predict_all(X, smooth=smooth)

    def predict_proba(self, X):
        """Class probabilities: a list of ``(n, k)`` arrays in the order of ``tasks_``."""
        return self.estimator_.predict_proba(X)

    def predict(self, X):
        """Predicted classes ``(n, len(tasks_))``."""
        return self.estimator_.predict(X)

    def predict_trajectory(self, X, smooth=None):
        """Future boxes ``(n, horizon_, 4)`` (or centres) in pixels."""
        return self.estimator_.predict_trajectory(X, smooth=smooth)


def _require(name):
    try:
        return __import__(name)
    except ImportError:
        raise ImportError(f"ONNX export and inference need the package {name!r}: "
                          "pip install 'vrufeat[onnx]'") from None


def _encode(value):
    """JSON-able form of parameters and learned state (arrays and tuples kept typed)."""
    if isinstance(value, np.ndarray):
        return {"__ndarray__": value.tolist(), "dtype": str(value.dtype)}
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(v) for v in value]}
    if isinstance(value, list):
        return [_encode(v) for v in value]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise ValueError(f"cannot store a dict with non-string keys: {value!r}")
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    if isinstance(value, Path):
        return str(value)
    raise ValueError(f"cannot store a value of type {type(value).__name__} in the ONNX "
                     "metadata")


def _decode(value):
    if isinstance(value, dict):
        if "__ndarray__" in value:
            return np.asarray(value["__ndarray__"], dtype=value["dtype"])
        if "__tuple__" in value:
            return tuple(_decode(v) for v in value["__tuple__"])
        return {k: _decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return value
