"""Reading one of the autopilot's parameters (PARAM_REQUEST_READ by id -> PARAM_VALUE).

ArduPilot answers a read by id with the parameter's PARAM_VALUE, and an unknown id with
nothing (GCS_Param.cpp), so no answer after the attempts means "not there" (an older
firmware's name, for one). Integer parameters come as their value in the float field
(ArduPilot's C-cast encoding), which is what a limit in m/s needs.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Protocol

from crosswind.mavlink.codec import MavMessage, dialect
from crosswind.mavlink.param_spec import PARAM_ID_LEN

__all__ = ["read_param"]


class ParamReadLink(Protocol):
    @property
    def target(self) -> tuple[int, int] | None: ...

    async def send(self, msg: MavMessage) -> None: ...

    def subscribe(
        self, msg_type: str, callback: Callable[[MavMessage], None]
    ) -> Callable[[], None]: ...


async def read_param(link: ParamReadLink, name: str, *, timeout_s: float = 1.0,
                     attempts: int = 3) -> float | None:
    """The discovered autopilot's value of ``name``, or None (no autopilot, no answer)."""
    target = link.target
    if target is None or not 0 < len(name) <= PARAM_ID_LEN:
        return None
    answer: asyncio.Future[float] = asyncio.get_running_loop().create_future()

    def on_value(msg: MavMessage) -> None:
        if ((msg.get_srcSystem(), msg.get_srcComponent()) == target
                and msg.param_id == name and not answer.done()):
            answer.set_result(float(msg.param_value))

    unsubscribe = link.subscribe("PARAM_VALUE", on_value)
    try:
        for _ in range(attempts):
            await link.send(dialect.MAVLink_param_request_read_message(
                target[0], target[1], name.encode("ascii"), -1))
            try:
                return await asyncio.wait_for(asyncio.shield(answer), timeout_s)
            except TimeoutError:
                continue
        return None
    finally:
        unsubscribe()
        answer.cancel()
