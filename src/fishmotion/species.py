"""Species as data: body length, body wave, drag, skeleton layout and body profile, read from TOML files
shipped in ``fishmotion/data/species`` (each value with its source there).

A `Species` is fixed data, built once. `SpeciesTable` stacks several species into arrays indexed by species
number so that per-fish quantities are gathered with one fancy index (no loop over fish).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from functools import cache
from importlib import resources

import numpy as np

from .errors import FishmotionError

N_CENTERLINE_JOINTS = 15
N_POINTS = N_CENTERLINE_JOINTS + 2  # head tip, 15 joints, tail tip
N_JOINTS = N_CENTERLINE_JOINTS + 2  # 15 centerline joints + left and right pectoral fin
DEFAULT_SPECIES = "rainbow-trout"


@dataclass(frozen=True)
class Species:
    """One species. Lengths in metres where the name ends in ``_m``, else fractions of the body length."""

    name: str
    common_name: str
    build: str
    length_m: float
    wavelength_m: float
    wave_speed_mps: float
    speed_ratio: float
    glide_drag: float  # b of Eq. 3, per body length (a in L/s^2 for u in L/s)
    brake_drag: float
    fin_brake: float  # L/s^2, active pectoral braking in the last brake step
    burst_intensity: float
    glide_threshold: float  # fraction of cruising speed
    max_turn_deg: float
    turn_radius: float  # fraction of L
    colour: str
    points_x: tuple[float, ...]  # (17,) head tip, joints, tail tip
    amplitude: tuple[float, ...]  # (17,) A(x) / L
    half_width: tuple[float, ...]
    half_height: tuple[float, ...]
    pectoral_joint: int
    pectoral_offset: tuple[float, float, float]
    pectoral_length: float

    @property
    def cruise_speed_mps(self) -> float:
        """Steady speed at full wave intensity, u = (u/v)·v (Sec. IV.1)."""
        return self.speed_ratio * self.wave_speed_mps

    @property
    def tail_beat_hz(self) -> float:
        """Tail-beat frequency v/λ of the body wave (Eq. 1)."""
        return self.wave_speed_mps / self.wavelength_m

    @property
    def points_m(self) -> np.ndarray:
        """(17,) rest positions of the centerline points along X_b, metres from the head tip."""
        return np.asarray(self.points_x) * self.length_m

    def check(self) -> None:
        """Raise FishmotionError if the data are inconsistent."""
        for key in ("points_x", "amplitude", "half_width", "half_height"):
            if len(getattr(self, key)) != N_POINTS:
                raise FishmotionError(f"species {self.name}: {key} needs {N_POINTS} values")
        x = np.asarray(self.points_x)
        if x[0] != 0.0 or x[-1] != 1.0 or np.any(np.diff(x) <= 0):
            raise FishmotionError(f"species {self.name}: points_x must rise from 0 to 1")
        for key in ("length_m", "wavelength_m", "wave_speed_mps", "speed_ratio", "glide_drag", "brake_drag"):
            if not getattr(self, key) > 0:
                raise FishmotionError(f"species {self.name}: {key} must be positive")
        if not 0 <= self.pectoral_joint < N_CENTERLINE_JOINTS:
            raise FishmotionError(f"species {self.name}: pectoral_joint out of range")


def _species_dir():
    return resources.files("fishmotion") / "data" / "species"


def _load(text: str, origin: str) -> Species:
    raw = tomllib.loads(text)
    names = {f.name for f in fields(Species)}
    unknown = set(raw) - names
    missing = names - set(raw)
    if unknown or missing:
        raise FishmotionError(f"{origin}: unknown keys {sorted(unknown)}, missing keys {sorted(missing)}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()}
    species = Species(**values)
    species.check()
    return species


@cache
def species_names() -> tuple[str, ...]:
    """Names of the shipped species, sorted; the default first."""
    names = sorted(p.name[:-5] for p in _species_dir().iterdir() if p.name.endswith(".toml"))
    names.remove(DEFAULT_SPECIES)
    return (DEFAULT_SPECIES, *names)


@cache
def get_species(name: str = DEFAULT_SPECIES) -> Species:
    """The shipped species called ``name``; FishmotionError naming the choices if there is none."""
    if name not in species_names():
        raise FishmotionError(f"unknown species {name!r}; choose one of: {', '.join(species_names())}")
    path = _species_dir() / f"{name}.toml"
    return _load(path.read_text(), f"species file {name}.toml")



@dataclass(frozen=True, eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class SpeciesTable:
    """Several species stacked into arrays of shape (n_species, ...), gathered per fish by species index."""

    species: tuple[Species, ...]
    length_m: np.ndarray  # (S,)
    wavenumber: np.ndarray  # (S,) 2π/λ, 1/m
    angular_frequency: np.ndarray  # (S,) 2π v/λ, rad/s
    cruise_speed_mps: np.ndarray  # (S,)
    glide_drag: np.ndarray  # (S,) per body length
    brake_drag: np.ndarray  # (S,)
    fin_brake: np.ndarray  # (S,) L/s^2
    burst_intensity: np.ndarray  # (S,)
    glide_threshold: np.ndarray  # (S,)
    points_m: np.ndarray  # (S, 17) rest x of the centerline points, metres
    segment_m: np.ndarray  # (S, 16) segment lengths, metres
    amplitude_m: np.ndarray  # (S, 17) A(x), metres
    pectoral_joint: np.ndarray  # (S,) int
    pectoral_offset_m: np.ndarray  # (S, 3) fin base from its joint (forward, up, right), metres

    @classmethod
    def of(cls, species: tuple[Species, ...]) -> SpeciesTable:
        def arr(key):
            return np.array([getattr(s, key) for s in species], dtype=float)

        length = arr("length_m")
        points = np.array([s.points_m for s in species])
        return cls(
            species=tuple(species),
            length_m=length,
            wavenumber=2 * np.pi / arr("wavelength_m"),
            angular_frequency=2 * np.pi * arr("wave_speed_mps") / arr("wavelength_m"),
            cruise_speed_mps=np.array([s.cruise_speed_mps for s in species]),
            glide_drag=arr("glide_drag"),
            brake_drag=arr("brake_drag"),
            fin_brake=arr("fin_brake"),
            burst_intensity=arr("burst_intensity"),
            glide_threshold=arr("glide_threshold"),
            points_m=points,
            segment_m=np.diff(points, axis=1),
            amplitude_m=np.array([s.amplitude for s in species]) * length[:, None],
            pectoral_joint=np.array([s.pectoral_joint for s in species], dtype=np.int64),
            pectoral_offset_m=np.array([s.pectoral_offset for s in species]) * length[:, None],
        )

    def index(self, name: str) -> int:
        return [s.name for s in self.species].index(name)
