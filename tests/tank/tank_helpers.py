"""Helpers for tank tests that start fish where placement would not put them."""

from __future__ import annotations

import numpy as np

from fishmotion.state import heading_rotation


def parked(n: int) -> str:
    """The [[fish]] table of n trout given well apart mid-tank, to be `put` where a test wants them: placement
    refuses fish nearer the world or each other than their cruising tail beats need (`place.swing_m`), but a test
    may start them at rest in contact."""
    return f"[[fish]]\npositions = {[[1.5, 0.6, 0.2 + 0.2 * i] for i in range(n)]}\nheadings_deg = {[0.0] * n}\n"


def put(sim, positions, headings_deg) -> None:
    """Move the simulation's fish, before its first step, to heads at positions (N, 3) m, level, at headings."""
    st = sim.state
    st.position[:] = np.asarray(positions, float)
    st.rotation[:] = heading_rotation(np.radians(np.asarray(headings_deg, float)))
