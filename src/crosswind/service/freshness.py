"""While commanding, everything the guidance steers on must keep coming, and so must the
autopilot's answers: ArduPlane holds the last GUIDED targets for ever, so a silent stall of one
input (attitude, airspeed, position) or of the uplink (setpoints sent, none acknowledged) must
end in a hand-back, not in the aircraft flying its last heading on stale numbers.

No clock and no I/O here: the daemon feeds counts and its own time, every 100 ms.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["UPLINK", "WATCHED", "Freshness"]

UPLINK = "uplink (setpoint ACKs)"
#: the inputs that must keep coming while commanding (TelemetryAssembler.accepted)
WATCHED = ("position", "attitude", "airspeed")


class Freshness:
    """Progress of each watched count since the engagement; ``stale`` names the first one
    that has not moved for longer than the timeout."""

    def __init__(self) -> None:
        self._engaged_at = math.inf  # not engaged: nothing is stale
        self._counts: dict[str, float] = {}
        self._moved_at: dict[str, float] = {}
        self._acked = -1
        self._sent_at_answer = 0

    def engaged(self, now_s: float) -> None:
        """A new engagement: every clock starts now (nothing from before it counts)."""
        self._engaged_at = now_s
        self._moved_at = {name: now_s for name in self._counts}

    def released(self) -> None:
        self._engaged_at = math.inf

    def engaged_for(self, now_s: float) -> float:
        """Seconds since the engagement (-inf when not engaged)."""
        return now_s - self._engaged_at

    def observe(self, name: str, count: float, now_s: float) -> None:
        """An input's count of accepted messages."""
        if self._counts.get(name) != count:
            self._counts[name] = count
            self._moved_at[name] = now_s

    def observe_uplink(self, sent: int, acknowledged: int, now_s: float) -> None:
        """Setpoints sent and answered: the uplink is moving while an answer has come since
        the last look or nothing was sent since the last answer (the dead-band holds); it
        stalls when something sent stays unanswered."""
        if acknowledged != self._acked or sent <= self._sent_at_answer:
            self._acked, self._sent_at_answer = acknowledged, sent
            self._moved_at[UPLINK] = now_s

    def stale(self, now_s: float, timeout_s: float, names: tuple[str, ...]) -> str | None:
        """The first of ``names`` silent for more than ``timeout_s`` since the engagement."""
        for name in names:
            since = max(self._moved_at.get(name, -math.inf), self._engaged_at)
            if now_s - since > timeout_s:
                return name
        return None

    def _positions_outlived_answers(self, timeout_s: float) -> bool:
        """Whether positions kept coming for half the timeout after the uplink last moved.

        The ACKs come down the same link as the positions: when both stop together the
        downlink failed, and the daemon's telemetry timeout says so ("telemetry lost"). Which
        of two watchdogs of one timeout saw it first was a race, and the operator was told
        "no uplink" for a dead downlink; the uplink is named only while the downlink lives."""
        engaged = self._engaged_at
        position = max(self._moved_at.get("position", -math.inf), engaged)
        uplink = max(self._moved_at.get(UPLINK, -math.inf), engaged)
        return position - uplink > 0.5 * timeout_s

    def check(self, now_s: float, timeout_s: float, accepted: Mapping[str, float],
              uplink: tuple[int, int] | None, *, commanding: bool, home_missing: bool
              ) -> str | None:
        """One look (every 100 ms): observe the inputs' counts and the uplink's (sent,
        acknowledged), and while commanding name what has stalled: an input, the uplink, or
        the autopilot's HOME_POSITION that relative altitudes need."""
        for name in WATCHED:
            self.observe(name, accepted.get(name, 0), now_s)
        if uplink is not None:
            self.observe_uplink(*uplink, now_s)
        if not commanding:
            return None
        stale = self.stale(now_s, timeout_s, WATCHED)
        if stale is None and self._positions_outlived_answers(timeout_s):
            stale = self.stale(now_s, timeout_s, (UPLINK,))
        if stale is None and home_missing and self.engaged_for(now_s) > timeout_s:
            stale = "HOME_POSITION"
        return stale

