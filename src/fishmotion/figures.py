"""Figures a reader of the paper recognises (matplotlib, Agg): the amplitude envelope and body wave (Fig. 3),
the controllable body wave (Fig. 4), speed against time for burst, glide and brake (Sec. IV), and the turn
trajectories with their control polygons (Fig. 7)."""

from __future__ import annotations

import numpy as np

from .errors import FishmotionError
from .exporters import AtomicFile
from .species import get_species

FIGURES = ("envelope", "controllable-wave", "speed", "trajectories")


def swum_envelope(species: str) -> np.ndarray:
    """(17,) each midline point's sideways swing about the path of a cruising fish, / L: the amplitude of a sine at
    the tail-beat frequency fitted to 4 s of the simulated body (A(x) on the inextensible spine)."""
    from .api import simulate_motion

    s = get_species(species)
    rec = simulate_motion("cruise", seconds=4.0, fps=200.0, species=species)
    t, side = rec.times, -rec.stack("points")[:, 0, :, 2]  # heading +X: the fish's left is −Z
    w = 2 * np.pi * s.wave_speed_mps / s.wavelength_m
    fit = np.linalg.lstsq(np.c_[np.sin(w * t), np.cos(w * t), np.ones_like(t)], side, rcond=None)[0]
    return np.hypot(fit[0], fit[1]) / s.length_m


def _figure_envelope(fig, species):
    s = get_species(species)
    x = np.asarray(s.points_x)
    a = np.asarray(s.amplitude)
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(x, a, "o-", color="tab:blue", label="A(x), the species' data")
    top.plot(x, swum_envelope(species), "s:", color="tab:orange", ms=4,
             label="as swum: each point's swing about the path (the spine turns segments, it does not stretch)")
    top.set_ylabel("A(x) / L")
    top.legend(fontsize=7, loc="upper left")
    top.set_title(f"Body wave amplitude at the joints ({s.common_name}), Eq. 1 / Fig. 3")
    k = 2 * np.pi * s.length_m / s.wavelength_m
    for i, phase in enumerate(np.linspace(0, 2 * np.pi, 6, endpoint=False)):
        bottom.plot(x, a * np.sin(k * x - phase), color=(0.1, 0.3 + 0.1 * i, 0.7), alpha=0.8)
    bottom.plot(x, a, "k--", lw=0.8)
    bottom.plot(x, -a, "k--", lw=0.8)
    bottom.set_xlabel("distance from the head tip, x / L")
    bottom.set_ylabel("Z_b / L")
    bottom.set_title("Body wave Z_b(x, t) = A(x) sin(2π/λ (x − v t)) at six instants of one beat (the formula)")


def _figure_controllable(fig, species):
    from .api import simulate_motion

    s = get_species(species)
    rec = simulate_motion("glide", seconds=4.0, fps=200.0, species=species)
    t = rec.times
    intensity = rec.stack("intensity")[:, 0]
    # the tail tip's sideways position about the path (the body frame's origin), toward the fish's left, as simulated
    pts = rec.stack("points")[:, 0]
    left = -rec.stack("rotation")[:, 0, :, 2]
    tail = np.einsum("ti,ti->t", pts[:, -1] - rec.stack("position")[:, 0], left) / s.length_m
    ax = fig.subplots(3, 1, sharex=True)
    normal = simulate_motion("cruise", seconds=4.0, fps=200.0, species=species)
    npts = normal.stack("points")[:, 0]
    ax[0].plot(t, -(npts[:, -1, 2] - normal.stack("position")[:, 0, 2]) / s.length_m, color="tab:blue")
    ax[0].set_title("normal body wave: tail tip sideways, / L (Eq. 1, cruising)")
    ax[1].plot(t, intensity, color="tab:orange")
    ax[1].set_title("square wave I(t) of a burst-and-glide fish")
    ax[2].plot(t, tail, color="tab:green")
    ax[2].set_title("controllable body wave Z'_b = Z_b · I(t) (Eq. 2): the same fish's tail tip, / L")
    ax[2].set_xlabel("time, s")
    fig.suptitle(f"Controllable body wave, Fig. 4 ({s.common_name})")


def _figure_speed(fig, species):
    from .api import simulate_motion

    s = get_species(species)
    ax = fig.subplots(1, 1)
    for name, colour in (("burst", "tab:red"), ("glide", "tab:green"), ("brake", "tab:purple")):
        rec = simulate_motion(name, seconds=6.0, fps=60.0, species=species)
        ax.plot(rec.times, rec.stack("speed")[:, 0] / s.length_m, label=name, color=colour)
    ax.axhline(s.cruise_speed_mps / s.length_m, color="k", ls="--", lw=0.8, label="cruise u = (u/v)·v")
    ax.set_xlabel("time, s")
    ax.set_ylabel("speed, body lengths / s")
    ax.set_title(f"Speed of a {s.common_name.lower()} bursting, gliding and braking (Eq. 3–4)")
    ax.legend()


def _figure_trajectories(fig, species):
    from .species import SpeciesTable
    from .state import heading_rotation
    from .turns import bezier, plan_paths

    s = get_species(species)
    table = SpeciesTable.of((s,))
    ax = fig.subplots(1, 3)
    start = (table, np.zeros(1, int), np.zeros((1, 3)), heading_rotation(np.zeros(1)))
    for a, (motion, kw, title) in zip(ax, (("c-turn", {"angle_deg": np.array([150.0])}, "(a) C-shape turn, 150°"),
                                           ("l-turn", {}, "(b) L-shape turn, 90°: smooth, and sharp (P1 = P2)"),
                                           ("s-turn", {}, "(c) S-shape turn, offset 1 L"))):
        p = plan_paths(*start, motion, np.ones(1), **kw)
        curve = bezier(p, np.linspace(0, 1, 200))[0]
        if motion == "l-turn":  # the paper's Fig. 7b is the sharp one
            sharp = bezier(plan_paths(*start, motion, np.ones(1), sharp=True), np.linspace(0, 1, 200))[0]
            a.plot(sharp[:, 0], -sharp[:, 2], ":", color="tab:orange", lw=2)
        # seen from above: x forward to the right of the page, the fish's left (−z) up the page
        a.plot(p[0, :, 0], -p[0, :, 2], "o--", color="grey")
        for i, q in enumerate(p[0]):
            a.annotate(f"P{i}", (q[0], -q[2]), textcoords="offset points", xytext=(4, 4))
        a.plot(curve[:, 0], -curve[:, 2], color="tab:blue", lw=2)
        # equal scales; the flat S-turn gets its panel's height too (shrunk to its own, its top labels met the title)
        a.set_aspect("equal", adjustable="datalim")
        a.margins(0.1)
        a.set_title(title)
        a.set_xlabel("x, m")
    ax[0].set_ylabel("−z (fish's left), m")
    fig.suptitle(f"Turn trajectories as cubic Bezier curves, Fig. 7 ({s.common_name})")


_DRAW = {
    "envelope": (_figure_envelope, (8, 7)),
    "controllable-wave": (_figure_controllable, (9, 7)),
    "speed": (_figure_speed, (9, 5)),
    "trajectories": (_figure_trajectories, (13, 5)),
}


def draw_figure(name: str, out, species: str = "rainbow-trout") -> None:
    """Draw figure ``name`` to the PNG ``out`` (written to a temporary file, then renamed)."""
    if name not in _DRAW:
        raise FishmotionError(f"unknown figure {name!r}; choose one of: {', '.join(FIGURES)}")
    if not str(out).lower().endswith(".png"):
        raise FishmotionError(f"figures are PNG files; {str(out)!r} does not end in .png")
    get_species(species)
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    draw, size = _DRAW[name]
    fig = Figure(figsize=size, layout="constrained")
    draw(fig, species)
    target = AtomicFile(out)
    try:
        fig.savefig(target.tmp, dpi=110, format="png")
        target.commit()
    except BaseException:
        target.discard()
        raise
