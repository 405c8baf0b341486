"""A box-sequence trajectory network: MLP or GRU encoder, offsets in units of box height."""

import torch
from torch import nn

from .mirror import mirror_box_groups


class BoxTrajectoryNet(nn.Module):
    """Predict future box offsets from the observed box sequence and the ego action.

    Inputs are relative to the last observed box and measured in its height,
    so near and far pedestrians look alike; the output offsets are in the
    same units and multiplied back by ``scale``. In training, a random half
    of each batch is mirrored left-right (inputs in, outputs back out): the
    horizontal-flip augmentation, with the flipped target implied.

    Parameters
    ----------
    obs_len : int
        Observed frames ``T``.
    horizon : int
        Predicted frames.
    n_ego : int, default=0
        Width of the per-frame ego-action encoding (0: none).
    encoder : {"mlp", "gru"}, default="mlp"
        Flattened sequence through an MLP, or a GRU over time.
    hidden : int, default=256
        Width of the hidden layers (and GRU units).
    n_layers : int, default=2
        Hidden layers of the MLP head.
    dropout : float, default=0.1
        Dropout after each hidden layer.
    flip : bool, default=True
        Mirror a random half of each training batch.

    Examples
    --------
    >>> import torch
    >>> from estimators.nn.trajectory import BoxTrajectoryNet
    >>> net = BoxTrajectoryNet(obs_len=15, horizon=45, hidden=16)
    >>> out = net(seq=torch.zeros(2, 15, 8), pos=torch.zeros(2, 4), scale=torch.ones(2))
    >>> out.shape
    torch.Size([2, 45, 4])
    """

    def __init__(self, obs_len, horizon, n_ego=0, encoder="mlp", hidden=256, n_layers=2,
                 dropout=0.1, flip=True):
        super().__init__()
        self.horizon = horizon
        self.encoder = encoder
        self.flip = flip
        per_frame = 8 + n_ego
        if encoder == "gru":
            self.gru = nn.GRU(per_frame, hidden, batch_first=True)
            width = hidden + 4
        else:
            width = obs_len * per_frame + 4
        layers = []
        for _ in range(n_layers):
            layers += [nn.Linear(width, hidden), nn.GELU(), nn.Dropout(dropout)]
            width = hidden
        self.mlp = nn.Sequential(*layers)
        self.out = nn.Linear(width, horizon * 4)

    def forward(self, seq, pos, scale, ego=None):
        """Offsets ``(B, horizon, 4)`` from the last box, in units of ``scale``.

        Parameters
        ----------
        seq : tensor (B, T, 8)
            Boxes relative to the last box and frame differences (x1, y1, x2,
            y2 each), divided by the last box height.
        pos : tensor (B, 4)
            Centre of the last box relative to the image centre and its size,
            as fractions of the image (cx, cy, w, h).
        scale : tensor (B,)
            Last box height in units of the target offsets.
        ego : tensor (B, T, n_ego), optional
            Ego-action encoding per frame.
        """
        flipped = None
        if self.training and self.flip:
            flipped = torch.rand(len(seq), device=seq.device) < 0.5
            f = flipped[:, None, None]
            seq = torch.where(f, mirror_box_groups(seq), seq)
            pos = torch.where(flipped[:, None], pos * pos.new_tensor([-1, 1, 1, 1]), pos)
        parts = [seq] if ego is None else [seq, ego]
        frames = torch.cat(parts, dim=2)
        if self.encoder == "gru":
            z = torch.cat([self.gru(frames)[1][-1], pos], dim=1)
        else:
            z = torch.cat([frames.flatten(1), pos], dim=1)
        out = self.out(self.mlp(z)).view(len(seq), self.horizon, 4)
        if flipped is not None:
            out = torch.where(flipped[:, None, None], mirror_box_groups(out), out)
        return out * scale[:, None, None]
