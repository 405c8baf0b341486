"""A 1D ResNet-10 over time for window sequences, with one or several linear heads."""

import torch
from torch import nn

#: Statistics over time of each input feature that ``ResNet1d(stats=True)`` feeds its heads.
STATS = ("mean", "std", "min", "max", "diff_mean")


class BasicBlock1d(nn.Module):
    """Two 3-wide convolutions with batch norm and a residual connection.

    Parameters
    ----------
    in_channels, out_channels : int
        Channels in and out.
    stride : int, default=1
        Stride of the first convolution; a 1x1 projection matches the
        shortcut when the stride or the channel count changes.
    """

    def __init__(self, in_channels, out_channels, stride=1):
        super().__init__()
        self.conv1 = nn.Conv1d(in_channels, out_channels, 3, stride=stride, padding=1,
                               bias=False)
        self.bn1 = nn.BatchNorm1d(out_channels)
        self.conv2 = nn.Conv1d(out_channels, out_channels, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm1d(out_channels)
        self.relu = nn.ReLU(inplace=True)
        self.shortcut = nn.Identity()
        if stride != 1 or in_channels != out_channels:
            self.shortcut = nn.Sequential(
                nn.Conv1d(in_channels, out_channels, 1, stride=stride, bias=False),
                nn.BatchNorm1d(out_channels))

    def forward(self, x):
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + self.shortcut(x))


class ResNet1d(nn.Module):
    """ResNet-10 with 1D convolutions over time.

    A stem convolution, four stages of one :class:`BasicBlock1d` each
    (channels ``width, 2 width, 4 width, 8 width``; stages 2-4 halve the
    time axis), global average pooling over time and one linear head per
    entry of ``n_outputs``: 1 + 4 x 2 convolutions + 1 linear = 10 layers.
    Windows are short (15-30 frames), so unlike the image ResNet the stem
    keeps the full time resolution and there is no max pooling.

    With ``stats=True`` the heads also see the batch-normalised statistics
    over time of every input feature (``STATS``: mean, standard deviation,
    minimum, maximum, mean first difference), the inputs of a linear model
    on ``vrufeat.temporal.TemporalPooling``: the network holds that linear
    model, which on a few hundred noisy tracks the convolutions alone did
    not match.

    Parameters
    ----------
    n_features : int
        Features per frame ``F`` of the input ``(batch, T, F)``.
    n_outputs : int or sequence of int, default=2
        Output size of each head (logits).
    width : int, default=64
        Channels of the first stage.
    dropout : float, default=0.0
        Dropout before the heads.
    stats : bool, default=False
        Also feed the heads the input's statistics over time.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn import ResNet1d
    >>> net = ResNet1d(n_features=6, n_outputs=[2, 4], width=8, stats=True).eval()
    >>> attention, orientation = net(torch.zeros(3, 15, 6))
    >>> tuple(attention.shape), tuple(orientation.shape)
    ((3, 2), (3, 4))
    """

    def __init__(self, n_features, n_outputs=2, width=64, dropout=0.0, stats=False):
        super().__init__()
        self.single = isinstance(n_outputs, int)
        sizes = [n_outputs] if self.single else list(n_outputs)
        widths = [width, 2 * width, 4 * width, 8 * width]
        self.stem = nn.Sequential(
            nn.Conv1d(n_features, width, 7, padding=3, bias=False),
            nn.BatchNorm1d(width), nn.ReLU(inplace=True))
        blocks, channels = [], width
        for i, w in enumerate(widths):
            blocks.append(BasicBlock1d(channels, w, stride=1 if i == 0 else 2))
            channels = w
        self.blocks = nn.Sequential(*blocks)
        self.dropout = nn.Dropout(dropout)
        self.stats = nn.BatchNorm1d(len(STATS) * n_features) if stats else None
        if stats:
            channels += len(STATS) * n_features
        self.heads = nn.ModuleList(nn.Linear(channels, k) for k in sizes)

    def embed(self, x):
        """The features ``(batch, 8 width)`` of input ``(batch, T, F)`` that the heads see.

        With ``stats``, the normalised ``STATS`` of each input feature follow.
        """
        z = self.blocks(self.stem(x.transpose(1, 2)))
        z = self.dropout(z.mean(dim=2))
        if self.stats is None:
            return z
        diff = x.diff(dim=1).mean(dim=1) if x.shape[1] > 1 else torch.zeros_like(x[:, 0])
        s = torch.cat([x.mean(dim=1), x.std(dim=1, correction=0), x.amin(dim=1),
                       x.amax(dim=1), diff], dim=1)
        return torch.cat([z, self.stats(s)], dim=1)

    def forward(self, x):
        z = self.embed(x)
        out = tuple(head(z) for head in self.heads)
        return out[0] if self.single else out


class MultiTaskCrossEntropy(nn.Module):
    """Weighted sum of per-task cross-entropies; targets ``-1`` are ignored.

    Parameters
    ----------
    task_weights : sequence of float
        Weight of each task's loss.
    class_weights : sequence of (Tensor or None), default=None
        Per-task class weights, as ``torch.nn.CrossEntropyLoss(weight=...)``.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn import MultiTaskCrossEntropy
    >>> loss = MultiTaskCrossEntropy([1.0, 0.5])
    >>> logits = (torch.zeros(2, 2), torch.zeros(2, 4))
    >>> float(loss(logits, torch.tensor([[0, -1], [1, 3]])))  # doctest: +ELLIPSIS
    1.3862...
    """

    def __init__(self, task_weights, class_weights=None):
        super().__init__()
        self.task_weights = [float(w) for w in task_weights]
        class_weights = class_weights or [None] * len(self.task_weights)
        self.losses = nn.ModuleList(
            nn.CrossEntropyLoss(weight=w, ignore_index=-1, reduction="sum")
            for w in class_weights)

    def forward(self, outputs, target):
        total = outputs[0].new_zeros(())
        for i, (w, loss, out) in enumerate(zip(self.task_weights, self.losses, outputs)):
            y = target[:, i].long()
            known = y >= 0
            if known.any():
                # Mean over the known labels of this task (weighted as CrossEntropyLoss does).
                cw = loss.weight[y[known]].sum() if loss.weight is not None else known.sum()
                total = total + w * loss(out, y) / cw
        return total
