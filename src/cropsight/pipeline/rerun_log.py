"""``--rerun FILE.rrd``: images, depth and scalar series of a run on a rerun timeline.

Optional extra (``pip install 'cropsight[rerun]'``, rerun-sdk ≥ 0.23: ``set_time`` and
``Scalars``; tested with 0.41). Each frame is logged at its stream
position (timeline ``frame``) and time (timeline ``t_s``): the image, the depth (metres),
and every numeric leaf of the record (``route.angle_deg``...) as a scalar series.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cropsight.camera.frame import Frame
from cropsight.extras import require

__all__ = ["RerunLogger"]


def _leaves(record: dict[str, Any], prefix: str = ""):
    for key, value in record.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _leaves(value, f"{name}/")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield name, float(value)


class RerunLogger:
    """Log frames and records of one run into a rerun recording file."""

    def __init__(self, path: str | Path, app: str) -> None:
        self.rr = require("rerun")
        self.path = Path(path)
        self.recording = self.rr.RecordingStream(f"cropsight-{app}")
        self.recording.save(str(self.path))

    def log(self, position: int, frame: Frame, record: dict[str, Any]) -> None:
        """One frame: image, depth and the record's numeric values."""
        rr, rec = self.rr, self.recording
        rec.set_time("frame", sequence=position)
        rec.set_time("t_s", duration=float(frame.t_s))
        image = frame.color if frame.color is not None else frame.left
        if image is not None:
            rec.log("camera/image", rr.Image(image))
        if frame.depth is not None:
            rec.log("camera/depth", rr.DepthImage(np.nan_to_num(frame.depth, nan=0.0),
                                                  meter=1.0))
        for name, value in _leaves(record):
            if name not in ("frame",) and np.isfinite(value):
                rec.log(f"series/{name}", rr.Scalars(value))

    def close(self) -> None:
        """Flush and finish the file (its footer and manifest are written on disconnect)."""
        self.recording.flush()
        self.recording.disconnect()
