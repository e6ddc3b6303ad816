"""rotorkernel: numerics of a flexible rotor in two short journal bearings on power-law dampers.

Pure numerics (numpy + numba): parameters -> arrays -> arrays. No files, no
printing, no orchestration.
"""

from .cache import configure as _configure_cache

# before any kernel module defines a kernel: numba's cache folder follows the kernel sources
_configure_cache()

from .ensemble import EnsembleResult, ensemble
from .forces import bearing_force, journal_position
from .integrate import LYAPUNOV_D0, SweepResult, Trajectory, sweep, trajectory
from .orbits import Orbit, periodic_orbit
from .params import N_STATE, STATE_VARS, ModelParams, static_state
from .refine import AFTER_DIVERGENCE, AFTER_DIVERGENCE_CHOICES, MAX_STEPS_PER_REV, TOLERANCE
from .status import CONTINUED, DIVERGED, NOT_RUN, OK, RESTARTED, STATUS_NAMES, Status

__all__ = [
    "AFTER_DIVERGENCE", "AFTER_DIVERGENCE_CHOICES", "CONTINUED", "DIVERGED", "EnsembleResult",
    "LYAPUNOV_D0", "MAX_STEPS_PER_REV", "N_STATE", "NOT_RUN", "OK", "Orbit", "RESTARTED", "STATE_VARS",
    "STATUS_NAMES", "ModelParams", "Status", "SweepResult", "TOLERANCE", "Trajectory", "bearing_force",
    "ensemble", "journal_position", "periodic_orbit", "static_state", "sweep", "trajectory",
]
