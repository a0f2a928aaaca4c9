"""Show a run's recording inline in a Jupyter notebook (Rerun's notebook viewer, the ``notebook`` extra).

``show_recording(path)`` loads ``recording.rrd`` into a fresh recording stream and returns a
``rerun.notebook.Viewer`` widget (display it by leaving it last in a cell).
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError


def show_recording(path: str | os.PathLike, width: int | str = "auto", height: int | str = 600):
    """A notebook viewer widget of the recording file ``path`` (``InputError`` when the file or the
    ``notebook`` extra, ``rerun-notebook``, is missing)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"recording not found: {p} (a run with out=DIR and recording=True writes it)")
    import rerun as rr

    try:
        from rerun.notebook import HAS_NOTEBOOK, Viewer
    except ImportError:
        HAS_NOTEBOOK = False
    if not HAS_NOTEBOOK:
        raise InputError("showing a recording in a notebook needs the notebook extra: "
                         "pip install 'autoseg-sim[notebook]' (rerun-notebook)")
    rec = rr.RecordingStream("autoseg_sim", make_default=False)
    viewer = Viewer(recording=rec, width=width, height=height)
    rec.log_file_from_path(p)
    return viewer
