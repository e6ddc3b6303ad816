"""rotorkernel: numerics of a flexible rotor in two short journal bearings on power-law dampers.

Pure numerics (numpy + numba): parameters -> arrays -> arrays. No files, no
printing, no orchestration.
"""

from .forces import bearing_force, journal_position
from .integrate import LYAPUNOV_D0, SweepResult, sweep, trajectory
from .params import N_STATE, STATE_VARS, ModelParams, static_state
from .status import DIVERGED, NOT_RUN, OK, RESTARTED, STATUS_NAMES

__all__ = [
    "DIVERGED", "LYAPUNOV_D0", "N_STATE", "NOT_RUN", "OK", "RESTARTED", "STATE_VARS",
    "STATUS_NAMES", "ModelParams", "SweepResult", "bearing_force", "journal_position",
    "static_state", "sweep", "trajectory",
]
