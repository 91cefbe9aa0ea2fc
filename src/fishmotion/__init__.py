"""fishmotion: fish that burst, glide, brake and turn as real fish do (after Ueng & Chen 2014)."""

from .api import simulate_motion, write_motion
from .errors import FishmotionError
from .motions import MOTION_NAMES, MotionLibrary, default_library, shipped_motion
from .play import start_motion
from .recording import Frame, Recording, RecordingInfo
from .simulation import Simulation
from .species import Species, SpeciesTable, get_species, species_names
from .state import FishState, heading_rotation

__version__ = "0.1.0"

__all__ = [
    "MOTION_NAMES",
    "FishState",
    "FishmotionError",
    "Frame",
    "MotionLibrary",
    "Recording",
    "RecordingInfo",
    "Simulation",
    "Species",
    "SpeciesTable",
    "default_library",
    "get_species",
    "heading_rotation",
    "shipped_motion",
    "simulate_motion",
    "species_names",
    "start_motion",
    "write_motion",
]
