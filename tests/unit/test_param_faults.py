"""Bad parameter uploads to component 191 (issue 6): out of range, NaN, wrong type, unknown id,
geometry parameters during an approach, and a parameter file that survives SIGKILL mid-write.

Protocol rules checked (params.py, mavlink.io parameter protocol): a refused PARAM_SET is answered
with PARAM_VALUE carrying the value still in force, plus PARAM_ERROR to the requester and a
STATUSTEXT naming the rule; nothing is stored. GEOMETRY parameters set while a landing is
engaged are stored and echoed at once but DEFERRED: the running pattern keeps its values and the
next pattern (a new entry into GUIDED) uses them.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import pytest
from test_daemon_fakes import FBWA, GUIDED, Airframe, Flight

from crosswind.mavlink.codec import dialect

REAL32 = dialect.MAV_PARAM_TYPE_REAL32
INT32 = dialect.MAV_PARAM_TYPE_INT32


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


def at_a() -> Airframe:
    return Airframe(north=0.0, east=0.0, height=30.0, heading=0.0, airspeed=13.0)


async def engaged(tmp_path: Path) -> Flight:
    f = Flight(tmp_path, air=at_a())
    await f.start()
    await f.fly(1.0)
    f.plane.set_mode(GUIDED)
    await f.fly(2.0)
    assert f.daemon.controller is not None
    return f


def param_errors(f: Flight) -> list[tuple[str, int]]:
    return [(m.param_id, m.error) for m in f.plane.of_type("PARAM_ERROR")]


def stored(tmp_path: Path) -> dict[str, float]:
    path = tmp_path / "params.json"
    if not path.exists():
        return {}
    values: dict[str, float] = json.loads(path.read_text())["values"]
    return values


def send_param_set(f: Flight, name: str, value: float, ptype: int = REAL32) -> None:
    f.gcs_says(dialect.MAVLink_param_set_message(f.plane.system_id, 191, name.encode(), value,
                                                 ptype))


@pytest.mark.parametrize(("name", "value", "rule"), [
    ("CW_WIN_LAT", 51.0, "CW_WIN_LAT: 51 outside [0.5, 50]"),
    ("CW_BANK_MAX", 2.0, "CW_BANK_MAX: 2 outside [5, 45]"),
    ("CW_ENABLE", 2.0, "CW_ENABLE: 2 outside [0, 1]"),
    ("CW_TLM_TIMEOUT", -1.0, "CW_TLM_TIMEOUT: -1 outside [0.2, 30]"),
    ("CW_WIN_LAT", float("nan"), "CW_WIN_LAT: nan is not finite"),
    ("CW_WIN_HGT", float("inf"), "CW_WIN_HGT: inf is not finite"),
])
def test_out_of_range_or_non_finite_set_is_refused_with_the_old_value_echoed(
        tmp_path: Path, name: str, value: float, rule: str, reliability: Any) -> None:
    async def scenario() -> None:
        f = await engaged(tmp_path)
        old = f.daemon.values[name]
        send_param_set(f, name, value)
        await f.fly(0.25)
        assert f.daemon.values[name] == old
        assert f.param_values(name) == [old]
        assert param_errors(f) == [(name, dialect.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE)]
        assert rule in f.plane.statustexts()
        assert name not in stored(tmp_path)
        assert f.daemon.controller is not None  # the landing goes on
        await f.stop()

    run(scenario)
    reliability.record("parameters", "PARAM_SET out of range / NaN / inf", "refused")


def test_wrong_param_type_is_refused_even_with_a_valid_value(tmp_path: Path,
                                                             reliability: Any) -> None:
    async def scenario() -> None:
        f = await engaged(tmp_path)
        old = f.daemon.values["CW_MAX_ATTEMPT"]
        send_param_set(f, "CW_MAX_ATTEMPT", 2.0, INT32)
        await f.fly(0.25)
        assert f.daemon.values["CW_MAX_ATTEMPT"] == old
        assert f.param_values("CW_MAX_ATTEMPT") == [old]
        assert f"CW_MAX_ATTEMPT: type {INT32}, the rule is REAL32 ({REAL32})" in (
            f.plane.statustexts())
        await f.stop()

    run(scenario)
    reliability.record("parameters", "PARAM_SET with param_type INT32", "refused")


def test_unknown_parameter_is_refused_with_param_error_and_no_value(tmp_path: Path,
                                                                    reliability: Any) -> None:
    async def scenario() -> None:
        f = await engaged(tmp_path)
        before = dict(f.daemon.values)
        send_param_set(f, "CW_NOPE", 1.0)
        send_param_set(f, "THR_MAX", 100.0)  # an autopilot parameter sent to the wrong component
        await f.fly(0.25)
        assert f.daemon.values == before
        assert f.plane.of_type("PARAM_VALUE") == []
        assert param_errors(f) == [("CW_NOPE", dialect.MAV_PARAM_ERROR_DOES_NOT_EXIST),
                                   ("THR_MAX", dialect.MAV_PARAM_ERROR_DOES_NOT_EXIST)]
        assert stored(tmp_path) == {}
        await f.stop()

    run(scenario)
    reliability.record("parameters", "PARAM_SET of an unknown id", "refused", 2)


def test_geometry_set_during_the_approach_is_stored_but_deferred_to_the_next_pattern(
        tmp_path: Path, reliability: Any) -> None:
    # CW_PAT_MODE 0 asks for the straight-line pattern (CASE 0) and CW_WIN_LAT 3 m narrows the
    # window at G; the running CASE 2 landing with its 6 m window must not change mid-approach.
    async def scenario() -> None:
        f = await engaged(tmp_path)
        ctl = f.daemon.controller
        assert ctl is not None and int(ctl.pattern.case) == 2
        assert ctl.pattern.spec.window.lateral_m == 6.0
        send_param_set(f, "CW_PAT_MODE", 0.0)
        send_param_set(f, "CW_WIN_LAT", 3.0)
        await f.fly(1.0)
        assert f.daemon.values["CW_PAT_MODE"] == 0.0
        assert f.param_values("CW_PAT_MODE") == [0.0] and f.param_values("CW_WIN_LAT") == [3.0]
        assert f.daemon.params is not None
        await f.daemon.params.drain()  # the save runs off the event loop, after the reply
        on_disk = stored(tmp_path)
        assert (on_disk["CW_PAT_MODE"], on_disk["CW_WIN_LAT"]) == (0.0, 3.0)
        assert set(f.daemon.params.deferred) == {"CW_PAT_MODE", "CW_WIN_LAT"}
        assert "CW_PAT_MODE set, effective at the next pattern" in f.plane.statustexts()
        assert f.daemon.controller is ctl  # same plan, same window
        assert int(ctl.pattern.case) == 2 and ctl.pattern.spec.window.lateral_m == 6.0
        # The pilot leaves GUIDED and re-enters: the next pattern uses the stored values.
        f.plane.set_mode(FBWA)
        await f.fly(1.0)
        f.plane.set_mode(GUIDED)
        await f.fly(0.5)
        nxt = f.daemon.controller
        assert nxt is not None and nxt is not ctl
        assert int(nxt.pattern.case) == 0 and nxt.pattern.spec.window.lateral_m == 3.0
        await f.stop()

    run(scenario)
    reliability.record("parameters", "geometry PARAM_SET during the approach (stored, deferred)",
                       "no crash")


def test_live_parameter_during_the_approach_applies_at_once(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = await engaged(tmp_path)
        send_param_set(f, "CW_DB_ALT", 2.5)
        await f.fly(0.25)
        assert f.daemon.encoder is not None
        assert f.daemon.encoder.config.altitude_deadband_m == 2.5
        assert f.daemon.params is not None and "CW_DB_ALT" not in f.daemon.params.deferred
        await f.stop()

    run(scenario)


# -- the parameter file under SIGKILL ---------------------------------------------------------


WRITER = textwrap.dedent("""
    import sys
    from crosswind.mavlink.params import ParamStore

    store = ParamStore(sys.argv[1])
    names = [f"CW_P{i:02d}" for i in range(40)]
    old = {n: 1.0 for n in names}
    new = {n: 2.0 for n in names}
    store.save(old)
    print("ready", flush=True)
    while True:
        store.save(new)
        store.save(old)
""")


def test_parameter_file_killed_mid_write_always_holds_the_old_or_the_new_values(
        tmp_path: Path, reliability: Any) -> None:
    # A writer alternates two complete value sets as fast as it can (temp file, fsync, rename)
    # and is SIGKILLed at a random moment, 20 times: the file must parse and be one set whole.
    path = tmp_path / "params.json"
    rng = random.Random(6)
    torn_writes = 0
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    for attempt in range(20):
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE,
                                env=env)
        assert proc.stdout is not None
        assert proc.stdout.readline() == b"ready\n"
        with contextlib.suppress(subprocess.TimeoutExpired):  # it never exits by itself
            proc.wait(rng.uniform(0.0, 0.05))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        doc = json.loads(path.read_text())
        assert doc["format"] == "crosswind-params", attempt
        assert set(doc["values"].values()) in ({1.0}, {2.0}), attempt
        assert len(doc["values"]) == 40, attempt
        leftovers = list(tmp_path.glob(".params.json.*.tmp"))
        torn_writes += len(leftovers)
        for tmp in leftovers:  # a temp file the kill interrupted: harmless, never loaded
            tmp.unlink()
    print(f"SIGKILL during a write (temp file left behind): {torn_writes} of 20")
    reliability.record("parameters", "SIGKILL while writing params.json", "no crash", 20)
