"""Stopping helper tasks: the one cancel-and-wait that every close() and the shutdown use.

A close() that cancels its tasks and awaits them sees a CancelledError from each one; that
is the expected end of a task *we* cancelled and is swallowed. A CancelledError that means
the caller itself has been cancelled meanwhile must propagate, or a shutdown could never be
interrupted. Telling the two apart by ``current_task().cancelling()`` alone is wrong when
the cleanup runs because of an earlier cancellation (the daemon's ``except CancelledError:
shut down, re-raise``): the count is already 1 there, and every close() would re-raise and
skip the rest of the cleanup. So the count is compared with its value when the call began,
as asyncio's own timeout() and TaskGroup do.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterable
from typing import Any

__all__ = ["cancel_and_wait"]


async def cancel_and_wait(tasks: Iterable[asyncio.Task[Any] | None]) -> list[BaseException]:
    """Cancel every task not yet done, wait for all of them, return the exceptions they ended
    with (for the caller to log). Re-raises CancelledError only for a cancellation of the
    calling task requested after this call began."""
    current = asyncio.current_task()
    baseline = current.cancelling() if current is not None else 0
    todo = [t for t in tasks if t is not None]
    for task in todo:
        if not task.done():
            task.cancel()
    errors: list[BaseException] = []
    for task in todo:
        try:
            await task
        except asyncio.CancelledError:
            if current is not None and current.cancelling() > baseline:
                raise
        except Exception as exc:  # the task's own failure: reported, not raised, at close
            errors.append(exc)
    return errors
