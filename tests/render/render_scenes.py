"""Small scenes for render and video tests: a little tank with a known school, sized to keep llvmpipe fast."""

from types import SimpleNamespace

import numpy as np

import fishmotion
from fishmotion import Recording, SpeciesTable, get_species


class Bed:
    def height_at(self, x, z):
        return 0.04 + 0.02 * np.sin(3 * np.asarray(x)) * np.cos(4 * np.asarray(z))


def small_tank():
    return SimpleNamespace(size=np.array([1.2, 0.6, 0.6]), seabed=Bed(), obstacles=[
        SimpleNamespace(shape="box", center=np.array([0.15, 0.15, 0.15]), size=np.array([0.12, 0.2, 0.12])),
        SimpleNamespace(shape="sphere", center=np.array([1.05, 0.12, 0.2]), size=np.array([0.08, 0.08, 0.08])),
        SimpleNamespace(shape="cylinder", center=np.array([0.6, 0.15, 0.08]), size=np.array([0.04, 0.25, 0.04])),
    ])


# fish spread over the front half of the tank, clear of each other and of the obstacles, two species
POSITIONS = np.array([[0.30, 0.40, 0.40], [0.55, 0.25, 0.45], [0.80, 0.42, 0.35], [1.00, 0.30, 0.45],
                      [0.45, 0.48, 0.30], [0.75, 0.18, 0.50]])
HEADINGS = np.radians([0.0, 180.0, 20.0, 160.0, -15.0, 190.0])


def school_recording(scene, seconds=0.2, fps=10.0, species=(0, 1, 0, 1, 0, 0)):
    table = SpeciesTable.of((get_species("rainbow-trout"), get_species("goldfish")))
    sp = np.asarray(species, np.int64)
    state = fishmotion.FishState(species=sp, position=POSITIONS.copy(), rotation=fishmotion.heading_rotation(HEADINGS),
                                 speed=table.cruise_speed_mps[sp].copy())
    rec = Recording()
    fishmotion.Simulation(table, fishmotion.default_library(), state, scene=scene).run(seconds, fps, [rec])
    return rec

