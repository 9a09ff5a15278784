"""cancel_and_wait: a cleanup after a cancellation completes; a cancellation during it does not
get lost; a helper task's own failure is returned, not raised."""

from __future__ import annotations

import asyncio

import pytest

from crosswind.aiotasks import cancel_and_wait


async def _forever() -> None:
    await asyncio.Event().wait()


async def _fails() -> None:
    raise ValueError("boom")


def test_a_cleanup_run_because_of_an_earlier_cancellation_stops_every_task() -> None:
    stopped: list[bool] = []

    async def owner() -> None:
        helpers = [asyncio.create_task(_forever()) for _ in range(3)]
        try:
            await asyncio.Event().wait()
        except asyncio.CancelledError:
            # cancelling() is 1 here: the old check re-raised on the first helper
            assert await cancel_and_wait(helpers) == []
            stopped.extend(h.cancelled() for h in helpers)
            raise

    async def main() -> None:
        task = asyncio.create_task(owner())
        await asyncio.sleep(0)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(main())
    assert stopped == [True, True, True]


def test_a_cancellation_that_arrives_during_the_wait_propagates() -> None:
    async def stubborn() -> None:
        try:
            await asyncio.Event().wait()
        except asyncio.CancelledError:
            await asyncio.sleep(10)  # slow to stop: the caller is cancelled while waiting

    async def main() -> None:
        helper = asyncio.create_task(stubborn())
        await asyncio.sleep(0)
        closer = asyncio.create_task(cancel_and_wait([helper]))
        await asyncio.sleep(0.01)
        closer.cancel()
        with pytest.raises(asyncio.CancelledError):
            await closer
        assert closer.cancelled()

    asyncio.run(main())


def test_failures_are_returned_and_finished_or_missing_tasks_are_fine() -> None:
    async def main() -> list[BaseException]:
        failed = asyncio.create_task(_fails())
        done = asyncio.create_task(asyncio.sleep(0))
        await asyncio.sleep(0.01)
        return await cancel_and_wait([failed, done, None, asyncio.create_task(_forever())])

    errors = asyncio.run(main())
    assert [type(e) for e in errors] == [ValueError]
    assert str(errors[0]) == "boom"
