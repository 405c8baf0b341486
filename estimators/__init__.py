"""The paper's models as scikit-learn estimators."""

from ._labels import known_labels, task_labels
from .attention import AttentionOrientationClassifier
from .crossing import ActionStates, AttributeStates, CrossingSVM, observed_labels
from .distraction import DistractionSVC
from .gait import GaitClassifier
from .trajectory import BoxTrajectoryRegressor, ConstantVelocity
from .vrunet import VRUNetEstimator

__all__ = ["ActionStates", "AttentionOrientationClassifier", "AttributeStates",
           "BoxTrajectoryRegressor", "ConstantVelocity", "CrossingSVM", "DistractionSVC",
           "GaitClassifier", "VRUNetEstimator", "known_labels", "observed_labels",
           "task_labels"]
