"""Status codes the kernels return and the store keeps, one per (zeta0, p, s) point.

:class:`Status` is an ``IntEnum``: numba compiles its members as integer
constants, and they compare equal to the int8 codes of a store. Each member has
one spelling in files and reports, :attr:`Status.text`.
"""

from enum import IntEnum


class Status(IntEnum):
    """Outcome of the integration of one point.

    NOT_RUN : not computed yet (the store's fill value).
    OK : integrated to the end; the section is valid.
    DIVERGED : eps left (0, 1) or the state stopped being finite at every step
        count tried; the section rows are NaN.
    RESTARTED : valid, but started from the study's initial state because the
        previous point diverged (``after_divergence = "initial"``), so
        continuation was broken here.
    CONTINUED : valid; the previous point diverged and this one started from
        that point's start state, the last good state of the chain
        (``after_divergence = "continue"``).
    """

    NOT_RUN = -1
    OK = 0
    DIVERGED = 1
    RESTARTED = 2
    CONTINUED = 3

    @property
    def text(self) -> str:
        """The code's one spelling in files and reports (``"not-run"``, ``"ok"``, ...)."""
        return self.name.lower().replace("_", "-")


NOT_RUN = Status.NOT_RUN
OK = Status.OK
DIVERGED = Status.DIVERGED
RESTARTED = Status.RESTARTED
CONTINUED = Status.CONTINUED

#: Text of every code, keyed by code (an int8 read from a store works as a key).
STATUS_NAMES = {st: st.text for st in Status}
