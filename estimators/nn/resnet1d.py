"""A 1D ResNet-10 over time for window sequences, with one or several linear heads."""

import math

import torch
from torch import nn

#: Statistics over time of each input feature that ``ResNet1d(stats=True)`` feeds its heads.
STATS = ("mean", "std", "min", "max", "diff_mean")


def temporal_stats(x):
    """The ``STATS`` over time of every feature of ``x (batch, T, F)``: ``(batch, 5 F)``.

    Statistic-major (every feature's mean, then every feature's standard
    deviation, ...), as ``vrufeat.temporal.TemporalPooling`` lays them out.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.resnet1d import temporal_stats
    >>> temporal_stats(torch.tensor([[[0.0], [1.0], [5.0]]])).tolist()  # mean std min max diff
    [[2.0, 2.1602468490600586, 0.0, 5.0, 2.5]]
    """
    # The mean first difference telescopes to (last - first) / (T - 1); so written, it
    # exports to ONNX, which has no operator for torch.diff.
    diff = ((x[:, -1] - x[:, 0]) / (x.shape[1] - 1) if x.shape[1] > 1
            else torch.zeros_like(x[:, 0]))
    return torch.cat([x.mean(dim=1), x.std(dim=1, correction=0), x.amin(dim=1),
                      x.amax(dim=1), diff], dim=1)


class BasicBlock1d(nn.Module):
    """Two 3-wide convolutions with batch norm and a residual connection.

    Parameters
    ----------
    in_channels, out_channels : int
        Channels in and out.
    stride : int, default=1
        Stride of the first convolution; a 1x1 projection matches the
        shortcut when the stride or the channel count changes.
    groups : int, default=1
        Independent channel groups (every convolution is grouped): the
        blocks of ``groups`` networks side by side.
    """

    def __init__(self, in_channels, out_channels, stride=1, groups=1):
        super().__init__()
        self.conv1 = nn.Conv1d(in_channels, out_channels, 3, stride=stride, padding=1,
                               groups=groups, bias=False)
        self.bn1 = nn.BatchNorm1d(out_channels)
        self.conv2 = nn.Conv1d(out_channels, out_channels, 3, padding=1, groups=groups,
                               bias=False)
        self.bn2 = nn.BatchNorm1d(out_channels)
        self.relu = nn.ReLU(inplace=True)
        self.shortcut = nn.Identity()
        if stride != 1 or in_channels != out_channels:
            self.shortcut = nn.Sequential(
                nn.Conv1d(in_channels, out_channels, 1, stride=stride, groups=groups,
                          bias=False),
                nn.BatchNorm1d(out_channels))

    def forward(self, x):
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + self.shortcut(x))


def _rowwise_linear(x, weight, bias):
    """``x @ weight.T + bias`` as a broadcast product summed over the inputs.

    Not a matrix product: BLAS kernels block the batch, so a row's rounding
    can depend on its place in the batch (on AVX2 CPUs, by about 1e-7), and
    predictions would then depend on the order of the windows. Works for one
    layer (``weight (out, in)``) and for one per member (``(members, out, in)``
    with ``x (batch, members, in)``).
    """
    return (x[..., None, :] * weight).sum(dim=-1) + bias


class RowwiseLinear(nn.Linear):
    """``nn.Linear`` computed one row at a time: a row's output ignores its batch.

    The same parameters and initialisation; see ``_rowwise_linear`` for why.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.resnet1d import RowwiseLinear
    >>> layer, x = RowwiseLinear(30, 2), torch.randn(20, 30)
    >>> bool(torch.equal(layer(x)[[5]], layer(x[[5]])))
    True
    """

    def forward(self, x):
        return _rowwise_linear(x, self.weight, self.bias)


class MemberLinear(nn.Module):
    """One ``nn.Linear(in_features, out_features)`` per ensemble member, applied in one call.

    Maps ``(batch, members, in_features)`` to ``(batch, members, out_features)``;
    each member's weights are initialised as ``nn.Linear`` initialises its own.

    Parameters
    ----------
    members, in_features, out_features : int
        Ensemble members and each member's input and output sizes.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.resnet1d import MemberLinear
    >>> tuple(MemberLinear(3, 8, 2)(torch.zeros(5, 3, 8)).shape)
    (5, 3, 2)
    """

    def __init__(self, members, in_features, out_features):
        super().__init__()
        self.in_features, self.out_features = in_features, out_features
        layers = [nn.Linear(in_features, out_features) for _ in range(members)]
        self.weight = nn.Parameter(torch.stack([lay.weight.detach() for lay in layers]))
        self.bias = nn.Parameter(torch.stack([lay.bias.detach() for lay in layers]))

    def forward(self, x):
        return _rowwise_linear(x, self.weight, self.bias)


class ResNet1d(nn.Module):
    """ResNet-10 with 1D convolutions over time, optionally an ensemble of them.

    A stem convolution, four stages of one :class:`BasicBlock1d` each
    (channels ``width, 2 width, 4 width, 8 width``; stages 2-4 halve the
    time axis), global average pooling over time and one linear head per
    entry of ``n_outputs``: 1 + 4 x 2 convolutions + 1 linear = 10 layers.
    Windows are short (15-30 frames), so unlike the image ResNet the stem
    keeps the full time resolution and there is no max pooling.

    With ``stats=True`` the heads also see the batch-normalised statistics
    over time of every input feature (``STATS``: mean, standard deviation,
    minimum, maximum, mean first difference), the inputs of a linear model
    on ``vrufeat.temporal.TemporalPooling``.

    ``members > 1`` holds that many independently initialised networks side
    by side (grouped convolutions: one forward pass, a packed ensemble), and
    ``linear_weight > 0`` one more member, ``linear``: one linear layer per
    head on the unnormalised statistics alone (``pooled_stats``), which the
    estimators set to a logistic regression and freeze before training. In
    training mode every member is trained on its own: each head returns the
    members' logits ``(batch, k, n_members)``, which
    :class:`MemberCrossEntropy` and :class:`MultiTaskCrossEntropy` score per
    member. In eval mode each head returns the log of the ensemble's
    probability ``(batch, k)`` in float64 (its softmax is that probability): the linear
    member's probability weighted ``linear_weight``, the mean of the
    convolutional members' the rest. On a few hundred noisy tracks one
    network's test score varies by several points with its seed, which the
    average over members reduces, and the linear member is the temporal
    statistics' logistic regression that one network alone lost to.

    Parameters
    ----------
    n_features : int
        Features per frame ``F`` of the input ``(batch, T, F)``.
    n_outputs : int or sequence of int, default=2
        Output size of each head (logits).
    width : int, default=64
        Channels of the first stage (of each member).
    dropout : float, default=0.0
        Dropout before the heads.
    stats : bool, default=False
        Also feed the heads the input's statistics over time.
    members : int, default=1
        Convolutional networks in the ensemble.
    linear_weight : float in [0, 1), default=0.0
        Weight of the linear member on the statistics (needs ``stats``); 0
        leaves it out.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn import ResNet1d
    >>> net = ResNet1d(n_features=6, n_outputs=[2, 4], width=8, stats=True).eval()
    >>> attention, orientation = net(torch.zeros(3, 15, 6))
    >>> tuple(attention.shape), tuple(orientation.shape)
    ((3, 2), (3, 4))
    >>> ensemble = ResNet1d(6, 2, width=8, stats=True, members=3, linear_weight=0.5)
    >>> tuple(ensemble.train()(torch.zeros(3, 15, 6)).shape)  # per member, for the loss
    (3, 2, 4)
    >>> proba = ensemble.eval()(torch.zeros(3, 15, 6)).exp()  # the ensemble's probabilities
    >>> torch.allclose(proba.sum(dim=1), torch.ones(3, dtype=torch.float64))
    True
    """

    def __init__(self, n_features, n_outputs=2, width=64, dropout=0.0, stats=False,
                 members=1, linear_weight=0.0):
        super().__init__()
        if members < 1:
            raise ValueError(f"members must be at least 1, got {members}")
        if not 0 <= linear_weight < 1:
            raise ValueError(f"linear_weight must be in [0, 1), got {linear_weight}")
        if linear_weight and not stats:
            raise ValueError("the linear member (linear_weight > 0) needs the statistics: set "
                             "stats=True (input_stats=True in the estimators)")
        self.single = isinstance(n_outputs, int)
        sizes = [n_outputs] if self.single else list(n_outputs)
        self.members, self.linear_weight = members, float(linear_weight)
        widths = [members * width * f for f in (1, 2, 4, 8)]
        self.stem = nn.Sequential(
            nn.Conv1d(n_features, widths[0], 7, padding=3, bias=False),
            nn.BatchNorm1d(widths[0]), nn.ReLU(inplace=True))
        blocks, channels = [], widths[0]
        for i, w in enumerate(widths):
            blocks.append(BasicBlock1d(channels, w, stride=1 if i == 0 else 2, groups=members))
            channels = w
        self.blocks = nn.Sequential(*blocks)
        self.dropout = nn.Dropout(dropout)
        n_stats = len(STATS) * n_features if stats else 0
        self.stats = nn.BatchNorm1d(n_stats) if stats else None
        if members == 1:
            self.heads = nn.ModuleList(RowwiseLinear(8 * width + n_stats, k) for k in sizes)
        else:
            self.heads = nn.ModuleList(MemberLinear(members, 8 * width + n_stats, k)
                                       for k in sizes)
        self.linear = (nn.ModuleList(RowwiseLinear(n_stats, k) for k in sizes)
                       if linear_weight else None)

    @property
    def ensemble(self):
        """Whether the heads combine several members."""
        return self.members > 1 or self.linear is not None

    def pooled_stats(self, x):
        """The ``STATS`` of every feature of ``(batch, T, F)``, unnormalised: ``(batch, 5 F)``."""
        return temporal_stats(x)

    def embed(self, x):
        """The features each head sees for input ``(batch, T, F)``, and the statistics.

        Returns ``(z, s)``: ``z`` is ``(batch, 8 width + n_stats)``, or
        ``(batch, members, 8 width + n_stats)`` with several members (each
        member's convolutional features, then the batch-normalised
        ``STATS``); ``s`` is the unnormalised statistics (``pooled_stats``),
        or None without ``stats``.
        """
        z = self.blocks(self.stem(x.transpose(1, 2)))
        z = self.dropout(z.mean(dim=2))
        if self.members > 1:
            z = z.view(len(z), self.members, -1)
        if self.stats is None:
            return z, None
        s = self.pooled_stats(x)
        norm = self.stats(s)
        if self.members > 1:
            return torch.cat([z, norm[:, None].expand(-1, self.members, -1)], dim=2), s
        return torch.cat([z, norm], dim=1), s

    def _combine(self, i, z, s):
        """Head ``i``'s members' logits ``(batch, k, n_members)``, the linear member last."""
        logits = self.heads[i](z)
        logits = logits[:, :, None] if self.members == 1 else logits.transpose(1, 2)
        if self.linear is not None:
            logits = torch.cat([logits, self.linear[i](s)[:, :, None]], dim=2)
        return logits

    def _ensemble_log_proba(self, logits):
        """Log of the weighted mean of the members' probabilities, ``(batch, k)``, float64.

        In float64: torch computes ``exp`` and ``log`` of the elements that
        fill a SIMD vector and of the rest with different code, which differs
        in float32's last bit, so a window's float32 result would depend on
        its place in the batch.
        """
        logp = torch.log_softmax(logits.double(), dim=1)
        n_conv = self.members
        conv = torch.logsumexp(logp[:, :, :n_conv], dim=2) - math.log(n_conv)
        if self.linear is None:
            return conv
        return torch.logaddexp(conv + math.log(1 - self.linear_weight),
                               logp[:, :, n_conv] + math.log(self.linear_weight))

    def forward(self, x):
        z, s = self.embed(x)
        if not self.ensemble:
            out = tuple(head(z) for head in self.heads)
        else:
            out = tuple(self._combine(i, z, s) for i in range(len(self.heads)))
            if not self.training:
                out = tuple(self._ensemble_log_proba(o) for o in out)
        return out[0] if self.single else out


class MemberCrossEntropy(nn.CrossEntropyLoss):
    """``nn.CrossEntropyLoss`` that also scores ensemble logits ``(batch, k, n_members)``.

    A 1D target ``(batch,)`` is repeated for every member, so that each
    member of a :class:`ResNet1d` ensemble learns the labels on its own; 2D
    logits are scored as by ``nn.CrossEntropyLoss``.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn import MemberCrossEntropy
    >>> loss = MemberCrossEntropy()
    >>> float(loss(torch.zeros(4, 2, 3), torch.tensor([0, 1, 1, 0])))  # doctest: +ELLIPSIS
    0.6931...
    """

    def forward(self, input, target):
        if input.dim() == 3 and target.dim() == 1:
            target = target[:, None].expand(-1, input.shape[2])
        return super().forward(input, target)


class MultiTaskCrossEntropy(nn.Module):
    """Weighted sum of per-task cross-entropies; targets ``-1`` are ignored.

    Parameters
    ----------
    task_weights : sequence of float
        Weight of each task's loss.
    class_weights : sequence of (Tensor or None), default=None
        Per-task class weights, as ``torch.nn.CrossEntropyLoss(weight=...)``.

    The outputs may be ensemble logits ``(batch, k, n_members)``
    (:class:`ResNet1d` in training mode): each member is scored on its own and
    the task's loss is the mean over windows and members.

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
            if out.dim() == 3:  # an ensemble's members' logits: every member learns y
                y = y[:, None].expand(-1, out.shape[2])
            known = y >= 0
            if known.any():
                # Mean over the known labels of this task (weighted as CrossEntropyLoss does).
                cw = loss.weight[y[known]].sum() if loss.weight is not None else known.sum()
                total = total + w * loss(out, y) / cw
        return total
