"""Torch modules of the estimators (no scikit-learn code here)."""

from .resnet1d import BasicBlock1d, MemberCrossEntropy, MultiTaskCrossEntropy, ResNet1d

__all__ = ["BasicBlock1d", "MemberCrossEntropy", "MultiTaskCrossEntropy", "ResNet1d"]
