"""NA-CPG rhythm generators: the normalized asymmetric CPG and the original Hopf CPG.

Pure Python (numpy only for analysis helpers); the FMU slaves in components/nacpg_fmu adapt it.
"""

from .graph import Graph, chain, from_matrix, fully_connected, phases_from_lags
from .hopf import HopfCPG
from .limits import AMPLITUDE_MAX, OMEGA_MAX, RANGES
from .model import (
    INTEGRATION_SCHEMES,
    NACPG,
    NacpgSettings,
    PaperNACPG,
    PreciseNACPG,
    angle_from_phase,
    constraint,
    phase_from_angle,
)

__all__ = [
    "AMPLITUDE_MAX", "Graph", "HopfCPG", "INTEGRATION_SCHEMES", "NACPG", "NacpgSettings", "OMEGA_MAX", "PaperNACPG",
    "PreciseNACPG", "RANGES",
    "angle_from_phase", "chain", "constraint", "from_matrix", "fully_connected", "phase_from_angle",
    "phases_from_lags",
]
