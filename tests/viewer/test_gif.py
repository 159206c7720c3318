"""viewer.animation.save_gif: every frame in one palette (colours never shift), colours that appear
late included."""

from __future__ import annotations

import numpy as np
from PIL import Image

from uavai.viewer.animation import save_gif


def _frames(n: int) -> list[np.ndarray]:
    """White frames with a red square moving right; a blue square only in the last frame."""
    out = []
    for k in range(n):
        f = np.full((40, 60, 3), 255, dtype=np.uint8)
        f[10:20, 2 + k:12 + k] = (220, 20, 20)
        if k == n - 1:
            f[25:35, 40:50] = (20, 40, 230)
        out.append(f)
    return out


def test_every_frame_keeps_its_colours_a_late_one_included(tmp_path) -> None:
    frames = _frames(30)
    path = tmp_path / "a.gif"
    assert save_gif(path, frames, fps=10) == 30
    with Image.open(path) as im:
        assert im.n_frames == 30
        rgb = []
        for k in range(im.n_frames):
            im.seek(k)
            rgb.append(np.asarray(im.convert("RGB"), dtype=int))
    # the same drawn colour is the same colour in every frame
    assert all(tuple(f[15, 20]) == tuple(rgb[10][15, 20]) for f in rgb[10:19])
    # each frame's colours are those drawn (within quantisation), the late blue included
    for got, want in zip(rgb, frames, strict=True):
        assert np.abs(got - want.astype(int)).max() <= 24
    assert tuple(rgb[-1][30, 45]) != tuple(rgb[-1][5, 5])          # the blue square is not background
