"""The API reference's sections, in the order data flows through vrufeat.

Each section names modules; ``conf.py`` lists every public name of each module (its
``__all__``, or the public names defined in it where it has none) in ``api.rst``, so a
name added to a module appears without editing the docs. A public module of ``vrufeat``
or ``estimators`` that no section names fails the build: add it to a section (or to
``NOT_API`` with the reason).
"""

SECTIONS = [
    ("Data sets and tracks",
     "Loaders of JAAD, PIE, pose files, the bundled sample and the synthetic generator; "
     "the :class:`~vrufeat.datasets.Track` / :class:`~vrufeat.datasets.TrackSet` data "
     "model and the task vocabulary (:doc:`guide/data_model`, :doc:`guide/datasets`).",
     ["vrufeat.datasets", "vrufeat.tasks", "vrufeat.validation"]),
    ("Windows",
     "Tracks cut into samples before a Pipeline, and training-time augmentation of them "
     "(:doc:`guide/data_model`, :doc:`guide/protocols`).",
     ["vrufeat.windows", "vrufeat.augment"]),
    ("Features",
     "Transformers from windows to model inputs, and the guard against inputs that leak "
     "the label (:doc:`guide/leakage`).",
     ["vrufeat.boxes", "vrufeat.motion", "vrufeat.pose", "vrufeat.temporal",
      "vrufeat.scene", "vrufeat.leakage"]),
    ("Estimators",
     "The paper's modular models, VRUNet and the trajectory models "
     "(:doc:`guide/models`).",
     ["estimators", "estimators.trajectory", "estimators.nn", "estimators.nn.resnet1d",
      "estimators.nn.vrunet", "estimators.nn.lstm", "estimators.nn.trajectory",
      "estimators.nn.mirror"]),
    ("Pretrained models",
     "The models shipped inside the package, their model cards, and all of them as one "
     "model for streaming (:doc:`guide/deployment`).",
     ["estimators.pretrained"]),
    ("Metrics",
     "Per-task average precision, trajectory errors, scorers, thresholds and "
     "track-level bootstrap (:doc:`guide/protocols`).",
     ["vrufeat.metrics"]),
    ("Video",
     "A video file to tracks with pose, and drawing predictions over frames "
     "(:doc:`guide/video`).",
     ["vrufeat.video", "vrufeat.video.render"]),
    ("Streaming",
     "Predictions one frame at a time (:doc:`guide/streaming`).",
     ["vrufeat.stream"]),
    ("Deployment",
     "ONNX export and runtime, skops persistence and the command line "
     "(:doc:`guide/deployment`).",
     ["estimators.onnx", "estimators.persistence", "vrufeat.cli"]),
    ("Distributed",
     "Searches and video batches on a Dask cluster (:doc:`guide/distributed`).",
     ["vrufeat.distributed"]),
]

#: Public modules that are not part of the API reference, with the reason.
NOT_API = {
    "vrufeat.__main__": "the entry point of ``python -m vrufeat`` (documented as vrufeat.cli)",
    "estimators.demo": "the README's ``make demo`` script",
}
