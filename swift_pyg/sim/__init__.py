"""The built-in multi-lane microscopic traffic simulator (car-following + lane changes)."""

from .analysis import space_time_speed
from .car_following import acceleration, idm, optimal_velocity, ovm
from .human import HumanDriving
from .road import LaneDrop, OnRamp, Road
from .simulator import RECORD_HZ, SIMULATOR_VERSION, Drivers, SimConfig, SimResult, Simulator, simulate

__all__ = [
    "Drivers",
    "HumanDriving",
    "LaneDrop",
    "OnRamp",
    "RECORD_HZ",
    "Road",
    "SIMULATOR_VERSION",
    "SimConfig",
    "SimResult",
    "Simulator",
    "acceleration",
    "idm",
    "optimal_velocity",
    "ovm",
    "simulate",
    "space_time_speed",
]
