"""Loaded at start-up by a ``rotorpipe`` process whose PYTHONPATH starts with this directory.

It makes deterministic the race of a scheduler that dies while a client message
waits in the client's batched stream (distributed/batched.py sends every 10 ms):
when the client finds the scheduler connection closed, a heartbeat
(distributed/client.py sends one every 5 s) is put in that stream first. The
stream then writes it on the closed comm and distributed logs "Batched Comm
Closed" at INFO with the CommClosedError traceback, every time instead of by
chance. Once the write has failed, the file named by ``RACE_MARKER_ENV`` is
written, so the test can tell that the race happened.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import os
import sys
from datetime import timedelta
from pathlib import Path

#: Environment variable: the file written once the batched write on the closed comm has failed.
RACE_MARKER_ENV = "ROTORPIPE_TEST_RACE_MARKER"
#: What the client sends the scheduler every ``distributed.client.heartbeat`` (distributed/client.py).
HEARTBEAT = {"op": "heartbeat-client"}
#: Bound on waiting for the stream to try the write (its interval is 10 ms).
STOP_WAIT = timedelta(seconds=10)


def _provoke(client_cls) -> None:
    reconnect = client_cls._reconnect

    async def _reconnect(self):
        stream = self.scheduler_comm
        stream.buffer.append(HEARTBEAT)  # as if sent in the last batching interval before the loss
        stream.waker.set()
        try:
            await stream.stopped.wait(timeout=STOP_WAIT)
        except TimeoutError:
            pass
        else:
            if stream.please_stop:  # set by the stream's abort after the failed write
                Path(os.environ[RACE_MARKER_ENV]).write_text("the batched write on the closed comm failed\n")
        return await reconnect(self)

    client_cls._reconnect = _reconnect


class _PatchingLoader(importlib.abc.Loader):
    def __init__(self, inner) -> None:
        self.inner = inner

    def create_module(self, spec):
        return self.inner.create_module(spec)

    def exec_module(self, module) -> None:
        self.inner.exec_module(module)
        _provoke(module.Client)


class _ClientFinder(importlib.abc.MetaPathFinder):
    """Patch distributed.client once it is imported, without importing it earlier."""

    def find_spec(self, name, path, target=None):
        if name != "distributed.client":
            return None
        sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        spec.loader = _PatchingLoader(spec.loader)
        return spec


if os.environ.get(RACE_MARKER_ENV):
    sys.meta_path.insert(0, _ClientFinder())
