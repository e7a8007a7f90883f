"""PNG figures: matplotlib on its file-only backend, and the one way a figure is saved.

Every PNG the project writes goes through :func:`save_png`: rendered in memory, then written
atomically (:func:`sbtwb_sim.fileio.write_atomic`), so an interruption never leaves half a file.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt

from .fileio import write_atomic

__all__ = ["pyplot", "save_png"]


def pyplot() -> Any:
    """``matplotlib.pyplot`` with the Agg backend (files only, no display needed)."""
    matplotlib.use("Agg", force=True)
    return plt


def save_png(fig: Any, path: str | Path, *, dpi: int) -> Path:
    """Render ``fig`` as PNG at ``dpi`` [dots per inch], write it to ``path``, close the figure.

    Returns
    -------
    Path
        ``path``.
    """
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    return write_atomic(Path(path), buffer.getvalue())
