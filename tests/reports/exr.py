"""Reading back the report's linear OpenEXR renders (the report writes them; only tests read)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np


def read_exr(path: Path) -> np.ndarray:
    """The RGB pixels of an OpenEXR file, as OpenEXR itself reads them (float32)."""
    import OpenEXR

    with OpenEXR.File(io.BytesIO(Path(path).read_bytes())) as f:
        return np.asarray(f.channels()["RGB"].pixels, dtype=np.float32)
