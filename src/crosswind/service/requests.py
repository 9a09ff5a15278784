"""What the daemon asks of the autopilot besides setpoints: STATUSTEXT for the ground station,
mode changes, the configured hand-back, DO_LAND_START.

The hand-back is the daemon's promise that it never leaves the aircraft on its last GUIDED
targets (which ArduPlane holds for ever): one the autopilot never answered (the link dark both
ways) stays ``owed`` and is applied again when the link returns (Daemon._retry_hand_back).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Coroutine
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from crosswind.mavlink.commands import CommandResult
from crosswind.mavlink.param_client import read_param
from crosswind.mavlink.session import LinkState, MavlinkSession
from crosswind.service.config import HandBack
from crosswind.service.setpoints import airspeed_mismatch
from crosswind.service.statustext import SEVERITY_INFO, SEVERITY_WARNING, statustext_chunks

__all__ = ["HAND_BACK_MODE", "AutopilotRequests"]

log = logging.getLogger("crosswind.daemon")

GUIDED, LOITER, RTL = 15, 12, 11
HAND_BACK_MODE = {HandBack.LOITER: LOITER, HandBack.RTL: RTL}


class AutopilotRequests:
    """Requests to the discovered autopilot over ``session_of()``; ``spawn`` runs a send in the
    daemon's task set; ``link_ok()`` says the link is up both ways (heartbeats and telemetry)."""

    def __init__(self, session_of: Callable[[], MavlinkSession | None],
                 spawn: Callable[[Coroutine[Any, Any, Any], str], None],
                 link_ok: Callable[[], bool]) -> None:
        self._session_of = session_of
        self._spawn = spawn
        self._link_ok = link_ok
        self._chunk_id = 0
        #: the reason of a hand-back the autopilot never answered (None: nothing owed)
        self.owed: str | None = None

    def statustext(self, text: str, severity: int = SEVERITY_INFO) -> None:
        """WARNING where the operator must act (hand-back, no plan), INFO for progress."""
        session = self._session_of()
        if session is None or session.link_state is not LinkState.CONNECTED:
            return
        self._chunk_id = self._chunk_id % 65535 + 1
        for msg in statustext_chunks(text, self._chunk_id, severity):
            self._spawn(session.send(msg), "statustext")

    async def set_mode(self, mode: int, why: str) -> CommandResult:
        session = self._session_of()
        assert session is not None
        result = await session.commands.send_command_long(
            mav.MAV_CMD_DO_SET_MODE, float(mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode))
        log.info("%s: mode %d -> %s", why, mode, result.name)
        return result

    async def hand_back(self, hand_back: HandBack, reason: str, again: bool = True) -> None:
        self.statustext(f"crosswind: hand-back ({hand_back.value}): {reason}"[:150],
                        SEVERITY_WARNING)
        mode = HAND_BACK_MODE.get(hand_back)
        if mode is None:
            return  # LEAVE: the mode stays, with the last setpoints sent (a climb-out or hold)
        result = await self.set_mode(mode, f"hand-back {hand_back.value}")
        if result is CommandResult.ACCEPTED:
            self.owed = None
            return
        log.error("hand-back to mode %d not accepted (%s)", mode, result.name)
        self.statustext(f"crosswind: hand-back to mode {mode} {result.name.lower()}: the "
                        "autopilot holds crosswind's last setpoints", SEVERITY_WARNING)
        if result is not CommandResult.TIMEOUT:
            return  # the autopilot answered and refused: its decision, not a lost request
        self.owed = reason
        if again and self._link_ok():
            # The link came back while the attempts were lost in the dark: no link-back
            # event is left to trigger the retry, so retry now (once).
            self.owed = None
            await self.hand_back(hand_back, reason, again=False)

    async def airspeed_limits(self, file_lo_mps: float, file_hi_mps: float
                              ) -> tuple[float, float] | None:
        """The autopilot's AIRSPEED_MIN and AIRSPEED_MAX (ARSPD_FBW_MIN / _MAX before
        ArduPlane 4.5), m/s, said when the aircraft file's range is not inside them; None
        when neither pair answers."""
        session = self._session_of()
        if session is None:
            return None
        for names in (("AIRSPEED_MIN", "AIRSPEED_MAX"), ("ARSPD_FBW_MIN", "ARSPD_FBW_MAX")):
            lo = await read_param(session, names[0])
            hi = await read_param(session, names[1]) if lo is not None else None
            if lo is not None and hi is not None and 0.0 < lo <= hi:
                text = airspeed_mismatch(file_lo_mps, file_hi_mps, lo, hi)
                if text is not None:
                    log.warning("%s", text)
                    self.statustext(text, SEVERITY_WARNING)
                return lo, hi
        log.info("the autopilot's airspeed limits were not read: the aircraft file's are used")
        return None

    async def land_start(self) -> bool:
        """DO_LAND_START: True if the autopilot took over the landing."""
        session = self._session_of()
        assert session is not None
        result = await session.commands.send_command_long(mav.MAV_CMD_DO_LAND_START)
        log.info("DO_LAND_START: %s", result.name)
        if result is CommandResult.ACCEPTED:
            return True
        self.statustext("crosswind: DO_LAND_START refused: continuing by setpoints",
                        SEVERITY_WARNING)
        return False
