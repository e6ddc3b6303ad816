"""Errors a user can fix; the CLI prints them on one line and exits with code 2."""


class UserError(Exception):
    """Bad input or an unusable environment: the message says what, why and how to fix it."""


class StudyError(UserError):
    """A study file (or a flag that overrides it) is invalid."""


class StoreError(UserError):
    """The output store cannot be used for this run (foreign study, locked, unwritable)."""
