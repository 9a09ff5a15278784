"""MAVLink protocol stack: transport (bytes) -> codec (frames) -> session (link) -> services.

Services on top of the session: CommandSender (COMMAND_LONG/INT with ACK), ParamServer (our
tunables), MissionClient (mission download) and the WPL 110 / .param / .params file formats.
"""

from crosswind.mavlink.codec import CodecCounters, MavCodec, signing_timestamp_now
from crosswind.mavlink.commands import CommandResult, CommandSender, NotConnectedError
from crosswind.mavlink.mission import (
    MissionClient,
    MissionError,
    MissionItem,
    WplError,
    format_wpl,
    items_after_land_start,
    parse_wpl,
)
from crosswind.mavlink.param_files import (
    ParamFileError,
    format_mp_param,
    format_qgc_params,
    parse_mp_param,
    parse_qgc_params,
)
from crosswind.mavlink.params import (
    ApplyDecision,
    ApplyOutcome,
    ParamServer,
    ParamSpec,
    ParamStore,
)
from crosswind.mavlink.session import LinkState, MavlinkSession, SessionConfig
from crosswind.mavlink.transport import (
    ConnectionSpec,
    ConnectionStringError,
    MavlinkError,
    Transport,
    open_transport,
    parse_connection,
)

__all__ = [
    "ApplyDecision",
    "ApplyOutcome",
    "CodecCounters",
    "CommandResult",
    "CommandSender",
    "ConnectionSpec",
    "ConnectionStringError",
    "LinkState",
    "MavCodec",
    "MavlinkError",
    "MavlinkSession",
    "MissionClient",
    "MissionError",
    "MissionItem",
    "NotConnectedError",
    "ParamFileError",
    "ParamServer",
    "ParamSpec",
    "ParamStore",
    "SessionConfig",
    "Transport",
    "WplError",
    "format_mp_param",
    "format_qgc_params",
    "format_wpl",
    "items_after_land_start",
    "open_transport",
    "parse_connection",
    "parse_mp_param",
    "parse_qgc_params",
    "parse_wpl",
    "signing_timestamp_now",
]
