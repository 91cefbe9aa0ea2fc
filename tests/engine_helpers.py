"""Helpers shared by the engine tests (a module of its own: `conftest` names clash across test folders)."""

import numpy as np


def segment_lengths(points):
    """(..., 16) distances between consecutive midline points."""
    return np.linalg.norm(np.diff(points, axis=-2), axis=-1)
