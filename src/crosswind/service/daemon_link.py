"""The layers under the daemon, bottom up: the transport, the tlog tap on it, the signing
codec and the MAVLink session; and the decision log beside them. Opened before anything is
sent: a signing-key problem is a ConfigError here, with no traffic yet."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from crosswind.mavlink.session import MavlinkSession, SessionConfig
from crosswind.mavlink.transport import Transport, open_transport
from crosswind.service.config import DaemonConfig
from crosswind.service.decision_log import DecisionLog, log_path
from crosswind.service.log_retention import make_room
from crosswind.service.signing import LinkSigning, SigningCodec
from crosswind.service.telemetry import message_rates
from crosswind.service.tlog import TlogTransport, TlogWriter, tlog_path

__all__ = ["OpenedLink", "open_link"]


@dataclass(frozen=True)
class OpenedLink:
    session: MavlinkSession
    tlog: TlogWriter | None
    decisions: DecisionLog | None
    signing: LinkSigning | None
    codec: SigningCodec | None  # None: unsigned


async def open_link(cfg: DaemonConfig, transport: Transport | None,
                    now: Callable[[], float]) -> OpenedLink:
    """Open the configured connection (or use ``transport``, for tests) and build the session
    on it; the logs go to state_dir/logs with one time stamp."""
    signing = LinkSigning.from_config(cfg)  # key problems: ConfigError, nothing sent yet
    cfg.state_dir.mkdir(parents=True, exist_ok=True)
    link = transport or await open_transport(cfg.mavlink.connection)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    tlog = decisions = None
    logs = cfg.state_dir / "logs"
    if cfg.tlog or cfg.decision_log:
        make_room(logs, cfg.min_free_mb)  # before the new logs: they are never deleted
    if cfg.tlog:
        tlog = TlogWriter(tlog_path(logs, stamp))
        link = TlogTransport(link, tlog)
    if cfg.decision_log:
        decisions = DecisionLog(log_path(logs, stamp))
    codec = None if signing is None else signing.make_codec(
        cfg.mavlink.system_id or SessionConfig.provisional_system_id, cfg.mavlink.component_id)
    session = MavlinkSession(
        link,
        SessionConfig(
            system_id=cfg.mavlink.system_id or None,
            autopilot_system_id=cfg.mavlink.autopilot_system_id or None,
            component_id=cfg.mavlink.component_id,
            heartbeat_timeout=cfg.mavlink.heartbeat_timeout_s,
            message_rates=message_rates(cfg.mavlink.telemetry_rate_hz),
        ),
        now=now,
        codec=codec,
    )
    if tlog is not None:
        session.subscribe("*", tlog.on_message)
    return OpenedLink(session, tlog, decisions, signing, codec)
