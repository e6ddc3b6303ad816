"""Interrupt handling: Ctrl-C and SIGTERM end a command cleanly, and never cut a start-up in half.

:func:`guarded` runs a command body: a :class:`~pipeline.errors.UserError` becomes
one line and exit code 2, an interruption one line and exit code 130, a runtime
fault one line and exit code 3 (:mod:`pipeline.execute.faults`).
:class:`DeferredInterrupts` holds the signals back while a cluster starts or
stops, or while a store is replaced.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import NoReturn

import typer
from rich.console import Console
from rich.markup import escape

from ..errors import UserError
from .faults import EXIT_FAULT, FaultContext, debug_requested, fault_message

#: Exit code of every refusal of bad input or an unusable environment.
EXIT_USAGE = 2
#: Exit code after Ctrl-C / SIGTERM (128 + SIGINT, the shell convention).
EXIT_INTERRUPTED = 130


def fail(console: Console, message: str) -> NoReturn:
    """Print ``message`` as the refusal, one ``error:`` line per line of it, and exit with :data:`EXIT_USAGE`."""
    for line in message.splitlines() or [message]:
        console.print(f"[bold red]error:[/] {escape(line)}", soft_wrap=True)
    raise typer.Exit(EXIT_USAGE)


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt


#: Fault context of a command that writes nothing: nothing can have been lost.
NO_CONTEXT = FaultContext("working", lambda: "nothing was written", "try again")


def guarded(console: Console, fn: Callable[[], None], interrupted: Callable[[], str] = lambda: "",
            context: Callable[[], FaultContext] = lambda: NO_CONTEXT) -> None:
    """Run a command body: user errors -> one line + exit 2; Ctrl-C or SIGTERM -> a line + exit 130;
    runtime faults (:mod:`pipeline.execute.faults`) -> one line + exit 3, with the traceback when debugging.

    ``interrupted`` gives what to add to the interruption message (e.g. how to resume);
    ``context`` what the command was doing and what is safe, for a fault's message.
    Any other exception is a bug and keeps its traceback.
    """
    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even where the parent ignored it
    try:
        fn()
    except UserError as exc:
        fail(console, str(exc))
    except KeyboardInterrupt:
        console.print(f"[yellow]interrupted[/]{escape(interrupted())}", soft_wrap=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except Exception as exc:
        message = fault_message(exc, context())
        if message is None:
            raise
        if debug_requested():
            console.print_exception()
        console.print(f"[bold red]error:[/] {escape(message)}", soft_wrap=True)
        raise typer.Exit(EXIT_FAULT) from None


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT in this process for the block (main thread only; elsewhere it does nothing).

    Processes started inside inherit the disposition, and Python keeps a SIGINT that its parent
    ignored ignored: the embedded cluster's worker processes, started here, never take the
    terminal's Ctrl-C (whose SIGINT goes to the whole process group), not even while they import.
    The client handles it and stops them. The price: a Ctrl-C during the block (the cluster's
    start-up, a few seconds) is lost, where one just after it works; before, it made the starting
    workers fail with a traceback each.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class DeferredInterrupts:
    """Hold SIGINT and SIGTERM while a cluster starts or stops, so it is never cut in half.

    A signal received inside the block is re-raised as KeyboardInterrupt when
    the block ends (or at :meth:`raise_if_received`). Outside the main thread,
    where handlers cannot be set, it does nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received: list[int] = []
        self.previous: dict[int, object] = {}

    def __enter__(self) -> DeferredInterrupts:
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, lambda signum, frame: self.received.append(signum))
                             for s in self.SIGNALS}
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for s, handler in self.previous.items():
            signal.signal(s, handler)
        self.previous = {}

    def raise_if_received(self) -> None:
        """Raise the KeyboardInterrupt held back during the block, if any."""
        if self.received:
            raise KeyboardInterrupt
