"""What the figure tests check of a written PNG: a real image, and not a blank one."""

import numpy as np

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def assert_png_drawn(path, min_size=(300, 300), min_ink=0.02) -> np.ndarray:
    """``path`` is a PNG at least ``min_size`` (rows, columns) pixels, its pixels vary and more
    than ``min_ink`` of them are not white (lines, text, filled areas); returns its RGB array."""
    from matplotlib.image import imread

    assert path.read_bytes()[:8] == PNG_SIGNATURE, path
    rgb = imread(path)[..., :3]
    assert rgb.shape[0] >= min_size[0] and rgb.shape[1] >= min_size[1], (path, rgb.shape)
    assert rgb.var() > 0, f"{path} is one flat colour"
    ink = float((rgb.min(axis=-1) < 0.9).mean())
    assert ink > min_ink, (path, ink)
    return rgb
