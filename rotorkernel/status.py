"""Status codes the kernels return and the store keeps, one per (zeta0, p, s) point."""

#: Not computed yet (the store's fill value).
NOT_RUN = -1
#: Integrated to the end; the section is valid.
OK = 0
#: eps left (0, 1) or the state stopped being finite; the section rows are NaN.
DIVERGED = 1
#: Valid, but started from the initial state because the previous point diverged,
#: so continuation was broken here.
RESTARTED = 2

STATUS_NAMES = {NOT_RUN: "not-run", OK: "ok", DIVERGED: "diverged", RESTARTED: "restarted"}


def is_valid(status: int) -> bool:
    """True where a point's section holds data (OK or RESTARTED)."""
    return status in (OK, RESTARTED)
