"""Motions whose answer is known, and how to stream them: the sane-answer probes' helpers.

Used by tests/test_sanity.py (the default models) and tests/test_pretrained.py (the
shipped ones): boxes of a pedestrian standing or walking sideways at 30 fps in
1920x1080 images, streamed one frame at a time through ``StreamPredictor``.
"""

import numpy as np

from vrufeat.stream import StreamPredictor

FPS, SIZE = 30, (1920, 1080)


def walk(speed, seconds, fps=FPS, height=180.0, x0=900.0, y0=500.0, jitter=0.0, rng=None):
    """Boxes moving sideways at ``speed`` box heights per second, from 0 to ``seconds``."""
    t = np.arange(int(round(seconds * fps)) + 1) / fps
    x = x0 + speed * height * t
    box = np.stack([x, np.full_like(x, y0), x + 0.4 * height, np.full_like(x, y0 + height)], 1)
    if jitter:
        box = box + rng.normal(0, jitter * height, box.shape)
    return box


def answers(model, boxes, fps=FPS, tasks=None):
    """Stream ``boxes`` at ``fps`` (no context: a video has none); the last frame's answer."""
    stream = StreamPredictor(model, tasks=tasks, fps=fps, image_size=SIZE)
    out = {}
    for frame, box in enumerate(boxes):
        out = stream.update(frame, ids=[0], boxes=[box]) or out
    return out[0]


def mirror(boxes):
    """Boxes mirrored left to right in the image."""
    return np.stack([SIZE[0] - boxes[:, 2], boxes[:, 1], SIZE[0] - boxes[:, 0], boxes[:, 3]], 1)


def centres(path):
    """The x of each box centre of a path (boxes or centres)."""
    return (path[:, 0] + path[:, 2]) / 2 if path.shape[1] == 4 else path[:, 0]


def path_speed(path, boxes, height, fps=FPS):
    """Speed of a predicted path's centre from the last observed box, in heights per second."""
    start = (boxes[-1, 0] + boxes[-1, 2]) / 2
    return (centres(path)[-1] - start) / height / (len(path) / fps)
