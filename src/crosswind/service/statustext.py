"""STATUSTEXT for the ground station: severities, MAVLink 2 chunking, the window line.

The daemon tells the operator what it decides (engaged, window at G, go-around, hand-back)
in STATUSTEXT, which the ground stations show and speak; texts longer than 50 bytes are sent as
MAVLink 2 chunks sharing an id.
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

SEVERITY_INFO, SEVERITY_WARNING = 6, 4
"""MAV_SEVERITY: INFO for progress, WARNING where the operator must act."""


def statustext_chunks(text: str, chunk_id: int, severity: int = SEVERITY_INFO) -> list[Any]:
    """STATUSTEXT messages for ``text``: MAVLink 2 chunks of 50 bytes sharing ``chunk_id``."""
    data = text.encode("utf-8", "replace")
    chunks = [data[i:i + 50] for i in range(0, len(data), 50)] or [b""]
    if len(chunks) > 1 and len(chunks[-1]) == 50:
        # A receiver ends a chunked text at a NUL: with a full last chunk it would wait for
        # more, so an empty chunk (all NUL) closes it.
        chunks.append(b"")
    ident = chunk_id if len(chunks) > 1 else 0
    return [mav.MAVLink_statustext_message(severity, c, ident, n) for n, c in
            enumerate(chunks)]


def window_text(window: Any, last_attempt: bool = False) -> str:
    """The window at G for the ground station; a miss on the last attempt is a hand-back."""
    decision = "land" if window.passed else ("hand back" if last_attempt else "go around")
    return (f"window at G: lateral {abs(window.lateral_m):.1f} m, height "
            f"{abs(window.height_m):.1f} m, airspeed {abs(window.airspeed_mps):.1f} m/s: "
            f"{decision}")


__all__ = ["SEVERITY_INFO", "SEVERITY_WARNING", "statustext_chunks", "window_text"]
