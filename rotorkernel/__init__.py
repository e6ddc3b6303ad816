"""rotorkernel: numerics of a flexible rotor in two short journal bearings on power-law dampers.

Pure numerics (numpy + numba): parameters -> arrays -> arrays. No files, no
printing, no orchestration.

The parameters, the state layout, the status codes and the defaults are imported with the
package; the kernels (``sweep``, ``trajectory``, ``ensemble``, ...) on first use, so that what
needs no kernel (reading and refusing a study file) never imports numba.
"""

import importlib
import sys
import types

from .cache import configure as _configure_cache

# before any kernel module defines a kernel: numba's cache folder follows the kernel sources
_configure_cache()

from .defaults import AFTER_DIVERGENCE, AFTER_DIVERGENCE_CHOICES, MAX_STEPS_PER_REV, TOLERANCE
from .params import N_STATE, STATE_VARS, ModelParams, static_state
from .status import CONTINUED, DIVERGED, NOT_RUN, OK, RESTARTED, STATUS_NAMES, Status

#: The package's names that the kernel modules (which import numba) define, by module.
KERNEL_NAMES = {
    "ensemble": ("EnsembleResult", "ensemble"),
    "forces": ("bearing_force", "journal_position"),
    "integrate": ("LYAPUNOV_D0", "SweepResult", "Trajectory", "sweep", "trajectory"),
    "orbits": ("Orbit", "periodic_orbit"),
}
_KERNEL_MODULE = {name: module for module, names in KERNEL_NAMES.items() for name in names}

__all__ = [
    "AFTER_DIVERGENCE", "AFTER_DIVERGENCE_CHOICES", "CONTINUED", "DIVERGED", "EnsembleResult",
    "LYAPUNOV_D0", "MAX_STEPS_PER_REV", "N_STATE", "NOT_RUN", "OK", "Orbit", "RESTARTED", "STATE_VARS",
    "STATUS_NAMES", "ModelParams", "Status", "SweepResult", "TOLERANCE", "Trajectory", "bearing_force",
    "ensemble", "journal_position", "periodic_orbit", "static_state", "sweep", "trajectory",
]


class _Package(types.ModuleType):
    """The package's module type: a kernel name is imported from its module on first use."""

    def __getattr__(self, name: str):
        module = _KERNEL_MODULE.get(name)
        if module is None:
            raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", self.__name__), name)
        super().__setattr__(name, value)
        return value

    def __setattr__(self, name: str, value) -> None:
        # importing the submodule ``rotorkernel.ensemble`` binds it to the package's name ``ensemble``;
        # that name is the kernel function, as it was when the package imported it eagerly
        if name in _KERNEL_MODULE and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(__all__))


sys.modules[__name__].__class__ = _Package
