"""Saving figures small: PNGs are quantised to a 256-colour palette (Pillow), which keeps
dense rasterised plots (thousands of antialiased trajectories) at a fraction of the size."""

from __future__ import annotations

import io
from pathlib import Path


def save_figure(fig, out: str, dpi: int = 110, palette: bool = True) -> str:
    """Save ``fig`` to ``out`` (the suffix picks the format); returns the path.

    PNG with ``palette``: rendered at ``dpi``, then quantised to 256 colours and saved
    optimised; other formats are saved as matplotlib writes them. The figure is closed.
    """
    import matplotlib.pyplot as plt
    path = Path(out)
    try:
        if path.suffix.lower() == '.png' and palette:
            from PIL import Image
            buf = io.BytesIO()
            fig.savefig(buf, format='png', dpi=dpi)
            buf.seek(0)
            with Image.open(buf) as im:
                im.convert('RGB').quantize(colors=256, method=Image.Quantize.FASTOCTREE,
                                           dither=Image.Dither.NONE).save(
                    path, format='PNG', optimize=True)
        else:
            fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return str(path)
