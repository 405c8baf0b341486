"""The VRUNet torch module: pose, box, scene, context encoders, task heads, trajectory decoder."""

import torch
from torch import nn

from .lstm import repeated_input_lstm
from .mirror import mirror_box_features, mirror_pose, mirror_trajectory
from .resnet1d import STATS, MultiTaskCrossEntropy, temporal_stats

#: Input modalities of VRUNet, in the order their encodings are fused.
MODALITIES = ("pose", "box", "scene", "context")
#: Trailing box features per frame that place the box in the image; those before them
#: describe its motion (the box relative to the last one, its frame difference, its shape).
BOX_PLACE = 4


class ConvEmbedding(nn.Module):
    """Two 3x3 convolutions with ReLU over a ``(T, P, C)`` sequence treated as an image.

    Time is the image height, the ``P`` points (17 keypoints; 1 for a box)
    the width and the ``C`` values per point the channels; strides shorten
    both. The output is a sequence ``(T', filters * P')`` for an LSTM. With
    ``P == 1`` the kernels are ``3 x 1``: a temporal convolution.

    Parameters
    ----------
    in_channels : int
        Values per point (3 for keypoints x, y, v).
    n_points : int
        Points per frame.
    filters : int, default=256
        Filters of both convolutions (the paper: 256).
    stride : int, default=2
        Stride of both convolutions (the paper: 2).

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.vrunet import ConvEmbedding
    >>> emb = ConvEmbedding(3, 17, filters=8)
    >>> emb(torch.zeros(2, 30, 17, 3)).shape
    torch.Size([2, 8, 40])
    """

    def __init__(self, in_channels, n_points, filters=256, stride=2):
        super().__init__()
        kw = 3 if n_points > 1 else 1
        sw = stride if n_points > 1 else 1
        self.convs = nn.Sequential(
            nn.Conv2d(in_channels, filters, (3, kw), (stride, sw), (1, kw // 2)), nn.ReLU(),
            nn.Conv2d(filters, filters, (3, kw), (stride, sw), (1, kw // 2)), nn.ReLU())
        with torch.no_grad():
            self.out_points = self.convs(torch.zeros(1, in_channels, 8, n_points)).shape[-1]
        self.out_features = filters * self.out_points

    def forward(self, x):
        """``x`` ``(B, T, P, C)`` -> ``(B, T', filters * P')``."""
        z = self.convs(x.permute(0, 3, 1, 2))  # (B, F, T', P')
        return z.permute(0, 2, 1, 3).flatten(2)


def _mlp(sizes, dropout):
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
        if dropout:
            layers.append(nn.Dropout(dropout))
    return nn.Sequential(*layers)


class SequenceEncoder(nn.Module):
    """Embedding, stacked LSTM and two fully connected layers (the paper's pose/box encoder).

    Parameters
    ----------
    in_channels, n_points : int
        Shape of one frame (see :class:`ConvEmbedding`).
    filters : int, default=256
        Embedding filters.
    stride : int, default=2
        Embedding stride.
    hidden : int, default=256
        LSTM units and width of the fully connected layers.
    layers : int, default=2
        Stacked LSTM layers.
    dropout : float, default=0.0
        Dropout after the fully connected layers.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.vrunet import SequenceEncoder
    >>> enc = SequenceEncoder(4, 1, filters=8, hidden=16)
    >>> out, (h, c) = enc(torch.zeros(3, 15, 1, 4))
    >>> out.shape, h.shape
    (torch.Size([3, 16]), torch.Size([2, 3, 16]))
    """

    def __init__(self, in_channels, n_points, filters=256, stride=2, hidden=256, layers=2,
                 dropout=0.0):
        super().__init__()
        self.embedding = ConvEmbedding(in_channels, n_points, filters, stride)
        self.lstm = nn.LSTM(self.embedding.out_features, hidden, num_layers=layers,
                            batch_first=True)
        self.fc = _mlp([hidden, hidden, hidden], dropout)
        self.out_features = hidden

    def forward(self, x):
        """``x`` ``(B, T, P, C)`` -> encoding ``(B, hidden)`` and the LSTM state ``(h, c)``."""
        _, (h, c) = self.lstm(self.embedding(x))
        return self.fc(h[-1]), (h, c)


class SceneEncoder(nn.Module):
    """The paper's scene branch over the mean scene mask ``(B, C, H, W)``.

    conv 3x3/256/s2, conv 3x3/256/s2, max-pool 2x2, conv 3x3/512/s2,
    conv 3x3/512/s2, max-pool 2x2, FC 1024, 1024, 256, 256 (ReLU throughout).
    The paper's table gives the pools stride 1; they have stride 2 here, since
    at 360x640 a stride-1 pool leaves a 512x22x39 map whose first FC layer
    alone would hold 450M weights.

    Parameters
    ----------
    in_channels : int, default=5
        Mask classes.
    size : tuple of int, default=(90, 160)
        Height and width of the mask.
    filters : tuple of 4 int, default=(256, 256, 512, 512)
        Filters of the four convolutions.
    fc : tuple of int, default=(1024, 1024, 256, 256)
        Widths of the fully connected layers.
    dropout : float, default=0.0
        Dropout after each fully connected layer.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.vrunet import SceneEncoder
    >>> enc = SceneEncoder(size=(36, 64), filters=(4, 4, 8, 8), fc=(16, 8))
    >>> enc(torch.zeros(2, 5, 36, 64)).shape
    torch.Size([2, 8])
    """

    def __init__(self, in_channels=5, size=(90, 160), filters=(256, 256, 512, 512),
                 fc=(1024, 1024, 256, 256), dropout=0.0):
        super().__init__()
        f1, f2, f3, f4 = filters
        conv = lambda a, b: [nn.Conv2d(a, b, 3, 2, 1), nn.ReLU()]  # noqa: E731
        self.convs = nn.Sequential(
            *conv(in_channels, f1), *conv(f1, f2), nn.MaxPool2d(2, ceil_mode=True),
            *conv(f2, f3), *conv(f3, f4), nn.MaxPool2d(2, ceil_mode=True), nn.Flatten())
        with torch.no_grad():
            flat = self.convs(torch.zeros(1, in_channels, *size)).shape[1]
        self.fc = _mlp([flat, *fc], dropout)
        self.out_features = fc[-1]

    def forward(self, x):
        """``x`` ``(B, C, H, W)`` -> ``(B, fc[-1])``."""
        return self.fc(self.convs(x))


class VRUNetModule(nn.Module):
    """The VRUNet multi-task network.

    Each modality in ``modalities`` has an encoder; their outputs are fused
    by concatenation along the channel axis and fed to one fully connected
    head per classification task and to the trajectory decoder. The paper's
    decoder (``traj_decoder="lstm"``) is an LSTM initialised with the box
    encoder's state (or, without boxes, with a projection of the fused
    encoding) that predicts the future boxes (or centres) as offsets from the
    last observed box, accumulated from one displacement per step;
    ``traj_decoder="mlp"`` instead reads the fused encoding together with the
    window's box motion and context features (every frame's, flattened) and
    the box's place in the image at the last frame through two
    fully connected layers of ``traj_hidden`` units and predicts all the
    offsets at once, as :class:`~estimators.BoxTrajectoryRegressor` does
    with the boxes and the vehicle's action. Offsets are in units of
    the last box's height (multiplied by ``traj_scale``, so near and far
    pedestrians move alike).

    With ``flip``, a random half of every training batch is mirrored
    left-right on the way in (boxes, keypoints, scene masks; the context is
    taken as mirror-invariant) and its outputs are mirrored back (the
    trajectory, and the classes ``mirror_classes`` permutes, such as
    orientation's left and right): horizontal-flip augmentation with the
    flipped targets implied. With ``flip_average``, evaluation averages the
    outputs of each window with the mirrored-back outputs of its mirror.

    Parameters
    ----------
    modalities : tuple of str, default=("pose", "box", "scene")
        Non-empty subset of ``MODALITIES``.
    box_features : int, default=12
        Values per frame of the box input: motion features, then the
        ``BOX_PLACE`` that place the box in the image.
    box_place : {"every", "last"}, default="every"
        Frames whose place in the image the box encoder reads: every frame
        (the paper's input), or the last only (the places of the earlier
        frames zeroed, their motion features kept).
    box_stats : bool, default=False
        Fuse the batch-normalised statistics over time of the box input
        (:func:`~estimators.nn.resnet1d.temporal_stats`) with the encodings.
    context_features : int, default=0
        Values per frame of the context input (used when "context" is a
        modality).
    n_classes : tuple of int, default=(2, 2, 4, 2, 2)
        Classes of each classification head (gait, attention, orientation,
        distraction, crossing).
    horizon : int, default=30
        Predicted frames (0: no trajectory output).
    traj_dim : {4, 2}, default=4
        Boxes (x1, y1, x2, y2) or centres (x, y) per predicted frame.
    filters : int, default=256
        Filters of the pose and box embeddings.
    stride : int, default=2
        Stride of the pose and box embeddings.
    hidden : int, default=256
        LSTM units and FC widths of the pose, box and decoder branches.
    lstm_layers : int, default=2
        Stacked LSTM layers of the encoders and the decoder.
    scene_channels : int, default=5
        Classes of the mean scene mask.
    scene_size : tuple of int, default=(90, 160)
        Height and width of the mean scene mask.
    scene_filters : tuple of 4 int, default=(256, 256, 512, 512)
        Filters of the scene convolutions.
    scene_fc : tuple of int, default=(1024, 1024, 256, 256)
        FC widths of the scene branch.
    context_hidden : int, default=64
        LSTM units of the context branch.
    head_hidden : int, default=128
        Hidden width of each task head.
    traj_decoder : {"lstm", "mlp"}, default="lstm"
        The paper's recurrent decoder, or fully connected layers over the
        fused encoding and the box and context windows (then ``obs_len`` is
        needed with either input).
    traj_hidden : int, default=256
        Width of the fully connected layers of the ``"mlp"`` decoder.
    obs_len : int or None, default=None
        Frames of the box and context inputs (``"mlp"`` decoder).
    dropout : float, default=0.0
        Dropout in the FC layers.
    flip : bool, default=False
        Mirror a random half of each training batch (pedestrians sharing a
        scene mask together).
    flip_average : bool, default=False
        Average each window's outputs with those of its mirror in evaluation.
    mirror_classes : tuple of (tuple of int or None), default=None
        Per head, the class order after a mirror (None: unchanged).

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.vrunet import VRUNetModule
    >>> net = VRUNetModule(("box",), box_features=12, filters=8, hidden=16, head_hidden=8,
    ...                    horizon=5)
    >>> out = net(box=torch.zeros(3, 15, 12), traj_scale=torch.ones(3))
    >>> [o.shape[1] for o in out[:5]], out[5].shape
    ([2, 2, 4, 2, 2], torch.Size([3, 5, 4]))
    """

    def __init__(self, modalities=("pose", "box", "scene"), box_features=12,
                 context_features=0, n_classes=(2, 2, 4, 2, 2), horizon=30, traj_dim=4,
                 filters=256, stride=2, hidden=256, lstm_layers=2, scene_channels=5,
                 scene_size=(90, 160), scene_filters=(256, 256, 512, 512),
                 scene_fc=(1024, 1024, 256, 256), context_hidden=64, head_hidden=128,
                 traj_decoder="lstm", traj_hidden=256, obs_len=None, dropout=0.0,
                 flip=False, flip_average=False, mirror_classes=None, box_place="every",
                 box_stats=False):
        super().__init__()
        unknown = set(modalities) - set(MODALITIES)
        if not modalities or unknown:
            raise ValueError(f"modalities must be a non-empty subset of {MODALITIES}, "
                             f"got {modalities!r}")
        self.modalities = tuple(m for m in MODALITIES if m in modalities)
        if traj_decoder not in ("lstm", "mlp"):
            raise ValueError(f"traj_decoder must be 'lstm' or 'mlp', got {traj_decoder!r}")
        if box_place not in ("every", "last"):
            raise ValueError(f"box_place must be 'every' or 'last', got {box_place!r}")
        self.box_place = box_place
        # Inputs whose every frame the "mlp" decoder reads.
        self.traj_windows = tuple(m for m in ("box", "context") if m in self.modalities)
        if traj_decoder == "mlp" and self.traj_windows and not obs_len:
            raise ValueError("traj_decoder='mlp' with the box or context input needs obs_len")
        self.horizon = horizon
        self.traj_dim = traj_dim
        self.lstm_layers = lstm_layers
        self.hidden = hidden
        self.flip = flip
        self.flip_average = flip_average
        perms = mirror_classes or (None,) * len(n_classes)
        if len(perms) != len(n_classes):
            raise ValueError(f"mirror_classes needs one entry per head ({len(n_classes)}), "
                             f"got {len(perms)}")
        self.mirror_classes = [None if p is None else torch.as_tensor(p) for p in perms]
        enc = {}
        if "pose" in self.modalities:
            enc["pose"] = SequenceEncoder(3, 17, filters, stride, hidden, lstm_layers, dropout)
        if "box" in self.modalities:
            enc["box"] = SequenceEncoder(box_features, 1, filters, stride, hidden,
                                         lstm_layers, dropout)
        if "scene" in self.modalities:
            enc["scene"] = SceneEncoder(scene_channels, scene_size, scene_filters, scene_fc,
                                        dropout)
        if "context" in self.modalities:
            enc["context"] = nn.LSTM(context_features, context_hidden, batch_first=True)
        self.encoders = nn.ModuleDict(enc)
        fused = sum(context_hidden if m == "context" else enc[m].out_features
                    for m in self.modalities)
        self.box_stats = None
        if box_stats and "box" in self.modalities:
            self.box_stats = nn.BatchNorm1d(len(STATS) * box_features)
            fused += len(STATS) * box_features
        self.heads = nn.ModuleList(
            nn.Sequential(nn.Linear(fused, head_hidden), nn.ReLU(), nn.Dropout(dropout),
                          nn.Linear(head_hidden, k)) for k in n_classes)
        if horizon > 0 and traj_decoder == "mlp":
            # Every frame's motion; the place: the last's.
            width = {"box": obs_len * (box_features - BOX_PLACE) + BOX_PLACE,
                     "context": obs_len * context_features}
            flat = fused + sum(width[m] for m in self.traj_windows)
            self.traj_mlp = nn.Sequential(_mlp([flat, traj_hidden, traj_hidden], dropout),
                                          nn.Linear(traj_hidden, horizon * traj_dim))
        elif horizon > 0:
            if "box" not in self.modalities:
                self.traj_init = nn.Linear(fused, 2 * lstm_layers * hidden)
            self.traj_decoder = nn.LSTM(fused, hidden, num_layers=lstm_layers,
                                        batch_first=True)
            self.traj_out = nn.Linear(hidden, traj_dim)

    def _traj_windows(self, inputs):
        """The flattened windows the "mlp" decoder reads besides the fused encoding.

        Every frame's motion features of the box and context, but the box's
        place in the image at the last frame only: fed at every frame, the
        places let the decoder recall the training videos' paths (on JAAD's
        val, 15 frames of places gave an MSE_1.5 of 806, the last frame's 750).
        """
        parts = []
        for m in self.traj_windows:
            if m == "box":
                box = inputs["box"]
                parts += [box[..., :-BOX_PLACE].flatten(1), box[:, -1, -BOX_PLACE:]]
            else:
                parts.append(inputs[m].flatten(1))
        return parts

    def _encoder_box(self, box):
        """The box encoder's input ``(B, T, 1, box_features)``, with ``box_place``'s places."""
        if self.box_place == "last":
            place = box[..., -BOX_PLACE:]
            place = torch.cat([torch.zeros_like(place[:, :-1]), place[:, -1:]], dim=1)
            box = torch.cat([box[..., :-BOX_PLACE], place], dim=2)
        return box.unsqueeze(2)

    def _encode_scene(self, scene, scene_id):
        if scene_id is None:
            return self.encoders["scene"](scene)
        # Pedestrians of one frame share one mask: encode each distinct mask once.
        ids, inverse = torch.unique(scene_id, return_inverse=True)
        first = torch.empty(len(ids), dtype=torch.long, device=scene.device)
        first.scatter_(0, inverse, torch.arange(len(scene_id), device=scene.device))
        return self.encoders["scene"](scene[first])[inverse]

    def forward(self, box=None, pose=None, scene=None, context=None, scene_id=None,
                traj_scale=None, flip_average=None):
        """Return the logits of every task and the trajectory offsets.

        Parameters
        ----------
        box : tensor (B, T, box_features)
            Box features (``estimators._vrunet_data.box_features``, standardised).
        pose : tensor (B, T, 17, 3)
            Body-relative keypoints x, y (``estimators._vrunet_data.pose_features``,
            standardised) and visibility, zeros where missing.
        scene : tensor (B, scene_channels, H, W)
            Mean scene masks.
        context : tensor (B, T, context_features)
        scene_id : tensor (B,) of int, optional
            Windows with the same id share their scene mask.
        traj_scale : tensor (B,), optional
            Last box height in units of the trajectory targets (needed with
            ``horizon > 0``).
        flip_average : bool, optional
            Whether evaluation averages over the mirrors (None: ``self.flip_average``).

        Returns
        -------
        tuple of tensor
            One ``(B, n_classes[i])`` logit tensor per task, then the offsets
            ``(B, horizon, traj_dim)`` from the last observed box.
        """
        inputs = {"box": box, "pose": pose, "scene": scene, "context": context}
        for m in self.modalities:
            if inputs[m] is None:
                raise ValueError(f"VRUNetModule needs the input {m!r}")
        if self.horizon and traj_scale is None:
            raise ValueError("VRUNetModule with a trajectory head needs traj_scale")
        if flip_average is None:
            flip_average = self.flip_average
        if not self.training and flip_average:
            # Two passes rather than one over a doubled batch: slicing a batch in
            # halves would fix the batch size in an exported (traced) graph.
            outputs = self._outputs(inputs, scene_id, traj_scale)
            *logits, traj = self._outputs(self._mirror(inputs), scene_id, traj_scale)
            back = self._unmirror(logits, traj)
            return tuple((a + b) / 2 for a, b in zip(outputs, back))
        if not (self.training and self.flip):
            return self._outputs(inputs, scene_id, traj_scale)
        if scene_id is None:
            first = next(v for v in inputs.values() if v is not None)
            flipped = torch.rand(len(first), device=first.device) < 0.5
        else:  # one draw per scene mask, so that its windows share one (mirrored) mask
            flipped = (torch.rand(int(scene_id.max()) + 1, device=scene_id.device)
                       < 0.5)[scene_id]
        mirrored = self._mirror(inputs)
        inputs = {k: None if v is None else torch.where(_per_window(flipped, v), mirrored[k], v)
                  for k, v in inputs.items()}
        *logits, traj = self._outputs(inputs, scene_id, traj_scale)
        back = self._unmirror(logits, traj)
        return tuple(torch.where(_per_window(flipped, a), b, a)
                     for a, b in zip((*logits, traj), back))

    @staticmethod
    def _mirror(inputs):
        """Every input mirrored left-right (the context is taken as mirror-invariant)."""
        box, pose, scene = inputs["box"], inputs["pose"], inputs["scene"]
        return {"box": None if box is None else mirror_box_features(box),
                "pose": None if pose is None else mirror_pose(pose),
                "scene": None if scene is None else torch.flip(scene, dims=[-1]),
                "context": inputs["context"]}

    def _unmirror(self, logits, traj):
        """Outputs of mirrored windows, mapped back to the unmirrored windows."""
        back = [z if p is None else z[:, p.to(z.device)]
                for z, p in zip(logits, self.mirror_classes)]
        return (*back, mirror_trajectory(traj))

    def _outputs(self, inputs, scene_id, traj_scale):
        parts, box_state = [], None
        for m in self.modalities:
            if m == "scene":
                parts.append(self._encode_scene(inputs["scene"], scene_id))
            elif m == "context":
                parts.append(self.encoders["context"](inputs["context"])[1][0][-1])
            elif m == "box":
                out, box_state = self.encoders["box"](self._encoder_box(inputs["box"]))
                parts.append(out)
                if self.box_stats is not None:
                    parts.append(self.box_stats(temporal_stats(inputs["box"])))
            else:
                parts.append(self.encoders["pose"](inputs["pose"])[0])
        fused = torch.cat(parts, dim=1)
        # Float32 outputs also under a bfloat16 autocast.
        logits = tuple(head(fused).float() for head in self.heads)
        n = fused.shape[0]
        if self.horizon == 0:
            return logits + (fused.new_zeros(n, 0, self.traj_dim, dtype=torch.float32),)
        if hasattr(self, "traj_mlp"):
            z = torch.cat([fused, *self._traj_windows(inputs)], 1)
            offsets = self.traj_mlp(z).float().view(n, self.horizon, self.traj_dim)
            return logits + (offsets * traj_scale.float()[:, None, None],)
        if box_state is None:
            h, c = torch.tanh(self.traj_init(fused)).view(
                n, 2, self.lstm_layers, self.hidden).permute(1, 2, 0, 3).contiguous()
            box_state = (h, c)
        if self.training or torch.onnx.is_in_onnx_export():
            steps, _ = self.traj_decoder(fused.unsqueeze(1).expand(n, self.horizon, -1),
                                         box_state)
        else:
            steps = repeated_input_lstm(self.traj_decoder, fused, box_state, self.horizon)
        offsets = torch.cumsum(self.traj_out(steps).float(), dim=1)
        return logits + (offsets * traj_scale.float()[:, None, None],)


def _per_window(mask, value):
    """``mask (B,)`` shaped to broadcast over ``value (B, ...)``."""
    return mask.view(-1, *([1] * (value.ndim - 1)))


class VRUNetLoss(nn.Module):
    """The paper's joint loss: ``sum_i w_i CE_i + w_traj * MSE``.

    Cross-entropies leave out windows whose label is -1; the MSE is over the
    trajectory offsets. The trajectory head's L2 term ``lambda * ||W||^2``
    is not added here: the estimator applies it as the optimiser's weight
    decay ``2 * w_traj * lambda`` on the trajectory parameters (the same
    gradient, without a pass over the weights in every batch).

    Parameters
    ----------
    task_weights : sequence of float
        Weight ``w_i`` of each task's cross-entropy.
    class_weights : sequence of (Tensor or None), default=None
        Per-task class weights.
    traj_weight : float, default=1.0
        Weight ``w_traj`` of the trajectory MSE.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.vrunet import VRUNetLoss
    >>> loss = VRUNetLoss([1.0])
    >>> out = (torch.zeros(2, 2), torch.ones(2, 3, 4))
    >>> target = {"labels": torch.tensor([[0], [-1]]), "trajectory": torch.zeros(2, 3, 4)}
    >>> round(float(loss(out, target)), 4)  # log(2) + 1
    1.6931
    """

    def __init__(self, task_weights, class_weights=None, traj_weight=1.0):
        super().__init__()
        self.classification = (MultiTaskCrossEntropy(task_weights, class_weights)
                               if len(task_weights) else None)
        self.traj_weight = float(traj_weight)

    def forward(self, outputs, target):
        *logits, traj = outputs
        total = traj.new_zeros(())
        if self.classification is not None:
            total = total + self.classification(logits, target["labels"])
        if traj.shape[1] and self.traj_weight:
            total = total + self.traj_weight * torch.mean((traj - target["trajectory"]) ** 2)
        return total
