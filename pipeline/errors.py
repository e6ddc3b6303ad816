"""Errors the CLI reports in one line: bad input (exit code 2) and runtime faults (exit code 3)."""


class UserError(Exception):
    """Bad input or an unusable environment: the message says what, why and how to fix it."""


class StudyError(UserError):
    """A study file (or a flag that overrides it) is invalid."""


class StoreError(UserError):
    """The output store cannot be used for this run (foreign study, locked, unwritable)."""


class RuntimeFault(Exception):
    """The environment failed while rotorpipe worked (not bad input); the CLI prints one line, exit code 3."""


class SegmentFailed(RuntimeFault):
    """A segment task failed on its workers beyond dask's retries.

    segment : which segment, in words (cell and s-range); error : the worker's exception.
    """

    def __init__(self, segment: str, error: BaseException) -> None:
        super().__init__(segment, error)
        self.segment = segment
        self.error = error

    def __str__(self) -> str:
        return f"segment {self.segment} failed: {one_line(self.error)}"


class CorruptStore(RuntimeFault):
    """A store failed verification: the message names the first bad chunk and the repair command."""


def one_line(exc: BaseException) -> str:
    """``Type: first line of the message`` of an exception, for a one-line report."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__
