"""Helpers for tank tests that start fish where placement would not put them."""

from __future__ import annotations

from pathlib import Path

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


def put_at_rest(sim, positions, headings_deg) -> None:
    """`put` the fish, and at rest: in the brake's rest stage, still, with no path (as a brake or a hold leaves
    a fish), its wave at cruising level."""
    from fishmotion.play import enter

    put(sim, positions, headings_deg)
    lib, st = sim.library, sim.state
    brake = lib.id("brake")
    enter(lib, st, np.arange(st.n), brake, lib.stage_names(brake).index("rest"))
    st.speed[:] = 0.0
    st.intensity[:] = 1.0
    st.on_path[:] = False


def mixed_fig13(folder, behaviour: str = "") -> Path:
    """A scenario file in folder: paper-fig13's tank and world with 30 trout, 8 eels and 30 goldfish placed at
    random (a mixed tank in which long eels and short fish meet); behaviour: [behaviour] lines added."""
    from fishmotion.tank.scenario import _scenarios_dir

    fig13 = (_scenarios_dir() / "paper-fig13.toml").read_text().replace("[behaviour]", "[behaviour]\n" + behaviour, 1)
    path = Path(folder) / "mixed.toml"
    path.write_text(fig13[:fig13.index("[[fish]]")] + "".join(
        f'[[fish]]\nspecies = "{name}"\ncount = {count}\n'
        for name, count in (("rainbow-trout", 30), ("european-eel", 8), ("goldfish", 30))))
    return path


def shipped_with(folder, name: str, behaviour: str) -> Path:
    """A scenario file in folder: the shipped scenario name with the [behaviour] lines behaviour added."""
    from fishmotion.tank.scenario import _scenarios_dir

    text = (_scenarios_dir() / f"{name}.toml").read_text()
    assert "[behaviour]" in text, name
    path = Path(folder) / f"{name}.toml"
    path.write_text(text.replace("[behaviour]", "[behaviour]\n" + behaviour, 1))
    return path
