"""Submitting the convergence audit's tasks (:mod:`pipeline.stages.audit`) on a connected cluster."""

from __future__ import annotations

from ..stages.audit import AuditPoint, AuditTask, audit_group
from .stages import TASK_RETRIES
from .cluster import Connection


def run_audit(conn: Connection, tasks: list[AuditTask]) -> list[AuditPoint]:
    """Submit one task per cell on the connected cluster; the points in task order."""
    futures = [conn.client.submit(audit_group, t, retries=TASK_RETRIES, pure=False) for t in tasks]
    points: list[AuditPoint] = []
    try:
        for fut in futures:
            points += fut.result()
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return points
