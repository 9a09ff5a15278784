"""Parameter server over a FakeTransport: list, read, set and its rejections."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import pytest

from crosswind.mavlink.codec import MavCodec, dialect
from crosswind.mavlink.params import (
    ApplyDecision,
    ApplyOutcome,
    ParamServer,
    ParamSpec,
    ParamStore,
    ParamStoreError,
    float32,
)
from crosswind.mavlink.session import MavlinkSession, SessionConfig

from . import FakeClock, FakeTransport

REAL32 = dialect.MAV_PARAM_TYPE_REAL32
SPECS = [
    ParamSpec("CW_KPATH_LINE", 0.1, 0.01, 1.0, "", "VF line gain kbar (eq. 7)"),
    ParamSpec("CW_CHI_INF", 0.5236, 0.1, 1.5708, "rad", "approach angle chi_inf (eq. 6)"),
    ParamSpec("CW_WIN_LAT", 6.0, 1.0, 20.0, "m", "landing window lateral limit"),
]


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


class Gcs:
    """A ground station on the far side of the fake transport."""

    def __init__(self, transport: FakeTransport) -> None:
        self.transport = transport
        self.tx = MavCodec(255, 190)
        self.rx = MavCodec(255, 190)
        self._read = 0

    def say(self, msg: Any) -> None:
        self.transport.inject(self.tx.encode(msg))

    def heard(self) -> list[Any]:
        """Messages our component sent since the last call."""
        new = self.transport.sent[self._read :]
        self._read = len(self.transport.sent)
        return [m for data in new for m in self.rx.feed(data)]

    def set(self, name: str, value: float, param_type: int = REAL32) -> None:
        self.say(dialect.MAVLink_param_set_message(1, 191, name.encode(), value, param_type))


def values(msgs: list[Any]) -> list[tuple[str, float, int, int]]:
    return [
        (m.param_id, m.param_value, m.param_index, m.param_count)
        for m in msgs
        if m.get_type() == "PARAM_VALUE"
    ]


def texts(msgs: list[Any]) -> list[str]:
    return [m.text for m in msgs if m.get_type() == "STATUSTEXT"]


async def setup(**kwargs: Any) -> tuple[ParamServer, Gcs, list[float]]:
    transport = FakeTransport()
    session = MavlinkSession(transport, SessionConfig(system_id=1), now=FakeClock())
    sleeps: list[float] = []

    async def fake_sleep(seconds: float) -> None:
        sleeps.append(seconds)
        await asyncio.sleep(0)

    server = ParamServer(session, SPECS, sleep=fake_sleep, **kwargs)
    return server, Gcs(transport), sleeps


def test_request_list_sends_every_parameter_with_index_and_count_paced() -> None:
    async def scenario() -> None:
        server, gcs, sleeps = await setup(list_interval=0.02)
        gcs.say(dialect.MAVLink_param_request_list_message(1, 191))
        await server.drain()
        assert values(gcs.heard()) == [
            ("CW_KPATH_LINE", float32(0.1), 0, 3),
            ("CW_CHI_INF", float32(0.5236), 1, 3),
            ("CW_WIN_LAT", 6.0, 2, 3),
        ]
        assert sleeps == [0.02, 0.02]  # one pause between consecutive values
        await server.close()

    run(scenario)


def test_a_new_list_request_restarts_the_listing() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.say(dialect.MAVLink_param_request_list_message(1, 191))
        await asyncio.sleep(0)  # first listing: value 0 sent, now pacing
        gcs.say(dialect.MAVLink_param_request_list_message(1, 191))
        await server.drain()
        assert [index for _, _, index, _ in values(gcs.heard())] == [0, 0, 1, 2]
        await server.close()

    run(scenario)


def test_requests_for_another_component_are_ignored_broadcast_is_answered() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.say(dialect.MAVLink_param_request_list_message(1, 1))  # the autopilot's
        await server.drain()
        assert gcs.heard() == []
        gcs.say(dialect.MAVLink_param_request_list_message(1, 0))  # MAV_COMP_ID_ALL
        await server.drain()
        assert len(values(gcs.heard())) == 3
        await server.close()

    run(scenario)


def test_read_by_id_and_by_index() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.say(dialect.MAVLink_param_request_read_message(1, 191, b"CW_WIN_LAT", -1))
        gcs.say(dialect.MAVLink_param_request_read_message(1, 191, b"", 1))
        # index >= 0 wins over the id (parameter protocol)
        gcs.say(dialect.MAVLink_param_request_read_message(1, 191, b"CW_WIN_LAT", 0))
        await server.drain()
        assert values(gcs.heard()) == [
            ("CW_WIN_LAT", 6.0, 2, 3),
            ("CW_CHI_INF", float32(0.5236), 1, 3),
            ("CW_KPATH_LINE", float32(0.1), 0, 3),
        ]
        gcs.say(dialect.MAVLink_param_request_read_message(1, 191, b"CW_NOPE", -1))
        gcs.say(dialect.MAVLink_param_request_read_message(1, 191, b"", 3))
        await server.drain()
        heard = gcs.heard()
        assert values(heard) == []
        assert texts(heard) == ["CW_NOPE: unknown parameter", "index 3 out of range"]
        await server.close()

    run(scenario)


def test_valid_set_is_applied_and_echoed() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.set("CW_WIN_LAT", 8.5)
        await server.drain()
        assert values(gcs.heard()) == [("CW_WIN_LAT", 8.5, 2, 3)]
        assert server["CW_WIN_LAT"] == 8.5
        await server.close()

    run(scenario)


def test_set_at_a_bound_not_representable_in_float32_is_accepted() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.set("CW_KPATH_LINE", 0.01)  # the minimum; 0.01 becomes 0.0099999998 on the wire
        await server.drain()
        assert values(gcs.heard()) == [("CW_KPATH_LINE", float32(0.01), 0, 3)]
        await server.close()

    run(scenario)


@pytest.mark.parametrize(
    ("value", "param_type", "reason"),
    [
        (25.0, REAL32, "CW_WIN_LAT: 25 outside [1, 20]"),
        (0.5, REAL32, "CW_WIN_LAT: 0.5 outside [1, 20]"),
        (math.nan, REAL32, "CW_WIN_LAT: nan is not finite"),
        (math.inf, REAL32, "CW_WIN_LAT: inf is not finite"),
        (8.0, dialect.MAV_PARAM_TYPE_INT32, "CW_WIN_LAT: type 6, the rule is REAL32 (9)"),
    ],
)
def test_rejected_set_echoes_the_old_value_and_says_why(
    value: float, param_type: int, reason: str
) -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.set("CW_WIN_LAT", value, param_type)
        await server.drain()
        heard = gcs.heard()
        assert values(heard) == [("CW_WIN_LAT", 6.0, 2, 3)]
        assert texts(heard) == [reason]
        assert server["CW_WIN_LAT"] == 6.0
        await server.close()

    run(scenario)


def test_set_of_unknown_id_gets_only_a_statustext() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.set("CW_NOPE", 1.0)
        await server.drain()
        heard = gcs.heard()
        assert values(heard) == []
        assert texts(heard) == ["CW_NOPE: unknown parameter"]
        await server.close()

    run(scenario)


def errors(msgs: list[Any]) -> list[tuple[int, int, str, int, int]]:
    return [
        (m.target_system, m.target_component, m.param_id, m.param_index, m.error)
        for m in msgs
        if m.get_type() == "PARAM_ERROR"
    ]


def test_rejections_also_send_param_error_to_the_requester() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.set("CW_NOPE", 1.0)
        gcs.set("CW_WIN_LAT", 99.0)
        gcs.say(dialect.MAVLink_param_request_read_message(1, 191, b"", 7))
        await server.drain()
        assert errors(gcs.heard()) == [
            (255, 190, "CW_NOPE", -1, dialect.MAV_PARAM_ERROR_DOES_NOT_EXIST),
            (255, 190, "CW_WIN_LAT", 2, dialect.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE),
            (255, 190, "", 7, dialect.MAV_PARAM_ERROR_DOES_NOT_EXIST),
        ]
        await server.close()

    run(scenario)


def test_a_refused_set_sends_param_error_before_the_old_value() -> None:
    # MAVSDK retransmits a PARAM_SET whose first answer is an unchanged PARAM_VALUE; the
    # error must come first so it completes the set (params.ParamServer._report).
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.set("CW_WIN_LAT", 99.0)
        await server.drain()
        kinds = [m.get_type() for m in gcs.heard()]
        assert kinds == ["PARAM_ERROR", "PARAM_VALUE", "STATUSTEXT"]
        await server.close()

    run(scenario)


def test_apply_callback_can_refuse_or_defer() -> None:
    calls: list[tuple[str, float, float]] = []

    def apply(name: str, old: float, new: float) -> ApplyDecision:
        calls.append((name, old, new))
        if name == "CW_WIN_LAT":
            return ApplyDecision(ApplyOutcome.REFUSED, "not during an approach")
        return ApplyDecision(ApplyOutcome.DEFERRED, "after landing")

    async def scenario() -> None:
        server, gcs, _ = await setup(on_set=apply)
        gcs.set("CW_WIN_LAT", 8.0)
        await server.drain()
        heard = gcs.heard()
        assert values(heard) == [("CW_WIN_LAT", 6.0, 2, 3)]
        assert texts(heard) == ["CW_WIN_LAT refused: not during an approach"]
        gcs.set("CW_CHI_INF", 0.75)
        await server.drain()
        heard = gcs.heard()
        assert values(heard) == [("CW_CHI_INF", 0.75, 1, 3)]
        assert texts(heard) == ["CW_CHI_INF set, effective after landing"]
        assert server.deferred == {"CW_CHI_INF": "after landing"}
        assert calls == [("CW_WIN_LAT", 6.0, 8.0), ("CW_CHI_INF", float32(0.5236), 0.75)]
        await server.close()

    run(scenario)


def test_apply_callback_that_raises_is_a_refusal() -> None:
    def apply(name: str, old: float, new: float) -> ApplyDecision:
        raise RuntimeError("controller busy")

    async def scenario() -> None:
        server, gcs, _ = await setup(on_set=apply)
        gcs.set("CW_WIN_LAT", 8.0)
        await server.drain()
        heard = gcs.heard()
        assert values(heard) == [("CW_WIN_LAT", 6.0, 2, 3)]
        assert texts(heard) == ["CW_WIN_LAT refused: apply failed: controller busy"]
        await server.close()

    run(scenario)


def test_only_set_values_are_stored_so_the_rest_follow_new_defaults(tmp_path: Path) -> None:
    path = tmp_path / "params.json"

    async def scenario() -> None:
        server, gcs, _ = await setup(store=ParamStore(path))
        gcs.set("CW_WIN_LAT", 9.0)
        await server.drain()
        await server.close()
        assert ParamStore(path).load() == {"CW_WIN_LAT": 9.0}
        # A later release (or an edited config file) changes another default: it applies.
        specs = [*SPECS[:1], ParamSpec("CW_CHI_INF", 0.7, 0.1, 1.5708), SPECS[2]]
        link = MavlinkSession(FakeTransport(), SessionConfig(system_id=1))
        restarted = ParamServer(link, specs, ParamStore(path))
        assert restarted["CW_CHI_INF"] == float32(0.7)
        assert restarted["CW_WIN_LAT"] == 9.0
        await restarted.close()

    run(scenario)


def test_values_survive_a_restart(tmp_path: Path) -> None:
    path = tmp_path / "params.json"

    async def scenario() -> None:
        server, gcs, _ = await setup(store=ParamStore(path))
        gcs.set("CW_WIN_LAT", 9.0)
        await server.drain()
        await server.close()
        restarted, _, _ = await setup(store=ParamStore(path))
        assert restarted["CW_WIN_LAT"] == 9.0
        assert restarted["CW_CHI_INF"] == float32(0.5236)
        assert restarted.load_warnings == []
        await restarted.close()

    run(scenario)


def test_stored_value_out_of_range_or_unknown_falls_back_to_default(tmp_path: Path) -> None:
    path = tmp_path / "params.json"
    ParamStore(path).save({"CW_WIN_LAT": 50.0, "CW_GONE": 1.0})

    async def scenario() -> None:
        server, _, _ = await setup(store=ParamStore(path))
        assert server["CW_WIN_LAT"] == 6.0
        assert server.load_warnings == [
            f"{path}: CW_GONE=1: unknown parameter; default used",
            f"{path}: CW_WIN_LAT=50: CW_WIN_LAT: 50 outside [1, 20]; default used",
        ]
        await server.close()

    run(scenario)


def test_local_set_is_validated_persisted_and_broadcast(tmp_path: Path) -> None:
    path = tmp_path / "params.json"

    async def scenario() -> None:
        server, gcs, _ = await setup(store=ParamStore(path))
        await server.set_value("CW_WIN_LAT", 4.0)
        assert values(gcs.heard()) == [("CW_WIN_LAT", 4.0, 2, 3)]
        assert ParamStore(path).load()["CW_WIN_LAT"] == 4.0
        with pytest.raises(ValueError, match=r"CW_WIN_LAT: 40 outside \[1, 20\]"):
            await server.set_value("CW_WIN_LAT", 40.0)
        with pytest.raises(ValueError, match="'CW_NOPE': unknown"):
            await server.set_value("CW_NOPE", 1.0)
        assert server["CW_WIN_LAT"] == 4.0
        await server.close()

    run(scenario)


def test_param_spec_rules() -> None:
    with pytest.raises(ValueError, match="CW_THIS_NAME_IS_TOO_LONG"):
        ParamSpec("CW_THIS_NAME_IS_TOO_LONG", 1.0, 0.0, 2.0)
    with pytest.raises(ValueError, match=r"default 3.0 is outside \[0.0, 2.0\]"):
        ParamSpec("CW_X", 3.0, 0.0, 2.0)
    with pytest.raises(ValueError, match="duplicate parameter names"):
        ParamServer(MavlinkSession(FakeTransport()), [SPECS[0], SPECS[0]])


def test_broadcast_requests_for_someone_elses_parameters_are_ignored_silently() -> None:
    # MAVProxy / pymavlink address the autopilot's parameters to component 0: RTL_ALT or an
    # index beyond ours is the autopilot's business, not a failure to report on every change.
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.say(dialect.MAVLink_param_set_message(1, 0, b"RTL_ALT", 50.0, REAL32))
        gcs.say(dialect.MAVLink_param_request_read_message(1, 0, b"RTL_ALT", -1))
        gcs.say(dialect.MAVLink_param_request_read_message(1, 0, b"", 512))
        await server.drain()
        assert gcs.heard() == []
        # ...while our own parameters still answer a broadcast
        gcs.say(dialect.MAVLink_param_set_message(1, 0, b"CW_WIN_LAT", 7.0, REAL32))
        await server.drain()
        assert values(gcs.heard()) == [("CW_WIN_LAT", 7.0, 2, 3)]
        await server.close()

    run(scenario)


def test_a_set_of_the_wrong_type_is_a_type_mismatch_with_the_old_value_echoed() -> None:
    async def scenario() -> None:
        server, gcs, _ = await setup()
        gcs.set("CW_WIN_LAT", 7.0, param_type=dialect.MAV_PARAM_TYPE_INT32)
        await server.drain()
        heard = gcs.heard()
        assert errors(heard) == [(255, 190, "CW_WIN_LAT", 2, 7)]  # MAV_PARAM_ERROR_TYPE_MISMATCH
        assert values(heard) == [("CW_WIN_LAT", 6.0, 2, 3)]
        assert server["CW_WIN_LAT"] == 6.0
        await server.close()

    run(scenario)


def test_a_switch_takes_only_whole_numbers() -> None:
    switch = ParamSpec("CW_SWITCH", 1.0, 0.0, 1.0, integer=True)
    assert switch.check(0.0) is None and switch.check(1.0) is None
    assert switch.check(0.5) == "CW_SWITCH: 0.5 is not a whole number"

    async def scenario() -> None:
        transport = FakeTransport()
        session = MavlinkSession(transport, SessionConfig(system_id=1), now=FakeClock())
        server = ParamServer(session, [switch])
        gcs = Gcs(transport)
        gcs.set("CW_SWITCH", 0.5)
        await server.drain()
        assert values(gcs.heard()) == [("CW_SWITCH", 1.0, 0, 1)]  # refused: the old value
        await server.close()

    run(scenario)


@pytest.mark.parametrize("text", ['{"format": "crosswind-params", "values": {"CW_WIN_LAT": 1e39}}',
                                  '{"format": "crosswind-params", "values": {"CW_WIN_LAT": 1'
                                  + "0" * 400 + "}}",
                                  "\xff\xfe not text"])
def test_a_store_with_values_no_single_can_hold_starts_on_the_defaults(
        tmp_path: Path, text: str) -> None:
    path = tmp_path / "params.json"
    path.write_bytes(text.encode("latin-1"))

    async def scenario() -> None:
        server, _, _ = await setup(store=ParamStore(path))  # no OverflowError
        assert server["CW_WIN_LAT"] == 6.0
        assert len(server.load_warnings) == 1 and str(path) in server.load_warnings[0]
        await server.close()

    run(scenario)


def test_a_store_that_cannot_be_read_at_all_is_fatal_and_says_which_file(tmp_path: Path) -> None:
    path = tmp_path / "params.json"
    path.mkdir()  # e.g. a bad bind mount: the stored CW_ENABLE cannot be known
    with pytest.raises(ParamStoreError, match=r"params\.json: cannot read: Is a directory"):
        ParamStore(path).load()
    assert path.is_dir()  # nothing moved or replaced


def test_a_local_set_asks_the_apply_callback_like_a_param_set() -> None:
    def refuse(name: str, old: float, new: float) -> ApplyDecision:
        return ApplyDecision(ApplyOutcome.REFUSED, "not during an approach")

    async def scenario() -> None:
        server, gcs, _ = await setup(on_set=refuse)
        with pytest.raises(ValueError, match="CW_WIN_LAT refused: not during an approach"):
            await server.set_value("CW_WIN_LAT", 4.0)
        assert server["CW_WIN_LAT"] == 6.0
        assert values(gcs.heard()) == []
        await server.close()

    run(scenario)


def test_entries_the_server_does_not_take_stay_in_the_file_until_set_here(tmp_path: Path) -> None:
    # A downgrade that does not know CW_NEWER, then an upgrade: the value is still there.
    path = tmp_path / "params.json"
    ParamStore(path).save({"CW_NEWER": 3.0, "CW_WIN_LAT": 50.0, "CW_CHI_INF": 0.6})

    async def scenario() -> None:
        server, gcs, _ = await setup(store=ParamStore(path))
        gcs.set("CW_KPATH_LINE", 0.2)
        await server.drain()
        assert ParamStore(path).load() == {"CW_NEWER": 3.0, "CW_WIN_LAT": 50.0,
                                           "CW_CHI_INF": float32(0.6),
                                           "CW_KPATH_LINE": float32(0.2)}
        gcs.set("CW_WIN_LAT", 7.0)  # set here: the stored out-of-range value is replaced
        await server.drain()
        assert ParamStore(path).load()["CW_WIN_LAT"] == 7.0
        await server.close()

    run(scenario)
