"""crosswind's parameters from an independent ground station (MAVSDK 4.x) through the plant.

Topology, as on the aircraft: the daemon talks to the SITL plant's UDP endpoint (its TELEM
port), MAVSDK to the plant's TCP endpoint (the GCS link); the plant routes between them like
ArduPilot, so MAVSDK reaches component 191 only through the "autopilot". Every test starts its
own plant (ports chosen by the OS, read from its ready line), its own daemon with a temporary
state directory, and always terminates both.

MAVSDK 4.1.0: ``ParamAsync.select_component(191, V1)`` raises ParamError(UNKNOWN) although the
selection IS made: the C++ ParamImpl::select_component stores the component and then returns
Result::Unknown unconditionally (cpp/src/mavsdk/plugins/param/param_impl.cpp, MAVSDK main,
Aug 2026). ``select_191`` accepts exactly that outcome, and the tests prove the selection by
reading parameters that only component 191 has.
"""

from __future__ import annotations

import asyncio
import os
import re
import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from crosswind.mavlink.params import ParamStore, float32
from crosswind.service.cmd_params import load_context

pytestmark = pytest.mark.integration
mavsdk = pytest.importorskip("mavsdk")

REPO = Path(__file__).resolve().parents[2]
READY = re.compile(r"crosswind-sitl ready: udpin:127\.0\.0\.1:(\d+) tcp:127\.0\.0\.1:(\d+)")
DAEMON_LINKED = "engagement starting -> passive"
GUARD_S = 30.0  # hang guard for process start-up and each MAVSDK call, not a speed check


def _stop(proc: subprocess.Popen[Any]) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=15.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


class Rig:
    """A plant, the daemon's config and state dir, and the daemon process (restartable)."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.state_dir = tmp / "state"
        self.plant: subprocess.Popen[str] | None = None
        self.daemon: subprocess.Popen[bytes] | None = None
        self.udp_port = self.tcp_port = 0
        self.config = tmp / "crosswind.yaml"
        self._starts = 0

    def start_plant(self) -> None:
        cmd = [sys.executable, "-m", "crosswind_sitl.cli", "--config-dir",
               str(REPO / "config" / "sitl"), "--home", "40.0,100.0,550", "--speedup", "5",
               "--seed", "3", "--endpoint", "udpin:127.0.0.1:0", "--endpoint",
               "tcp:127.0.0.1:0", "--airborne=-150,0,30,0,13"]
        with (self.tmp / "plant.err").open("wb") as err:  # a file: a full pipe would block it
            self.plant = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=err,
                                          text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        assert self.plant.stdout is not None
        ready, _, _ = select.select([self.plant.stdout], [], [], GUARD_S)
        line = self.plant.stdout.readline() if ready else ""
        match = READY.search(line)
        if match is None:
            _stop(self.plant)
            pytest.fail(f"crosswind-sitl did not start: {line!r}")
        self.udp_port, self.tcp_port = int(match.group(1)), int(match.group(2))
        self.config.write_text(yaml.safe_dump({
            "mavlink": {"connection": f"udpout:127.0.0.1:{self.udp_port}"},
            "landing": {"pattern": str(REPO / "config" / "landing" / "paper_table6.yaml"),
                        "aircraft": str(REPO / "config" / "aircraft.yaml")},
            "state_dir": str(self.state_dir),
            "logging": {"tlog": False, "decisions": False},
        }))

    def start_daemon(self) -> None:
        self._starts += 1
        log = self.tmp / f"daemon-{self._starts}.log"
        with log.open("wb") as out:
            self.daemon = subprocess.Popen(
                [sys.executable, "-m", "crosswind.service.cli", "run", "--config",
                 str(self.config)], cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
                env={**os.environ, "PYTHONUNBUFFERED": "1"})
        deadline = time.monotonic() + GUARD_S
        while DAEMON_LINKED not in log.read_text(errors="replace"):
            if self.daemon.poll() is not None or time.monotonic() > deadline:
                _stop(self.daemon)
                pytest.fail(f"daemon did not link up: {log.read_text(errors='replace')[-2000:]}")
            time.sleep(0.1)

    def stop_daemon(self) -> int:
        assert self.daemon is not None
        return _stop(self.daemon)

    def close(self) -> None:
        for proc in (self.daemon, self.plant):
            if proc is not None:
                _stop(proc)


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[Rig]:
    r = Rig(tmp_path)
    try:
        r.start_plant()
        r.start_daemon()
        yield r
    finally:
        r.close()


async def _guard(aw: Any) -> Any:
    return await asyncio.wait_for(aw, GUARD_S)


async def select_191(prm: Any) -> None:
    """Address component 191; tolerates MAVSDK 4.1.0's spurious UNKNOWN (module docstring)."""
    from mavsdk.plugins.param import ParamError, ParamResult, ProtocolVersion

    try:
        await _guard(prm.select_component(191, ProtocolVersion.V1))
    except ParamError as exc:
        assert exc.result == ParamResult.UNKNOWN, f"select_component failed: {exc}"


class Gcs:
    """MAVSDK as a ground station on the plant's TCP endpoint, parameters of component 191."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.mavsdk: Any = None
        self.prm: Any = None
        self.log: list[str] = []  # MAVSDK's own log lines, kept out of pytest's output

    async def __aenter__(self) -> Any:
        from mavsdk import ComponentType
        from mavsdk.asyncio import Configuration, Mavsdk
        from mavsdk.asyncio.plugins.param import ParamAsync

        def keep(level: Any, message: Any, file: Any, line: Any) -> bool:
            self.log.append(str(message))
            return True

        mavsdk.log_subscribe(keep)
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        self.mavsdk = Mavsdk(cfg)
        await self.mavsdk.__aenter__()
        await self.mavsdk.add_any_connection(f"tcpout://127.0.0.1:{self.port}")
        system = await self.mavsdk.first_autopilot(timeout_s=GUARD_S)
        assert system is not None, "MAVSDK did not discover the autopilot"
        self.prm = ParamAsync(system)
        await select_191(self.prm)
        return self.prm

    async def __aexit__(self, *exc: object) -> None:
        await self.mavsdk.__aexit__(None, None, None)


def _expected_defaults(rig: Rig) -> dict[str, float]:
    ctx = load_context(rig.config, state_dir=rig.tmp / "never-written")
    return {s.name: float32(s.default) for s in ctx.specs}


def test_gcs_lists_reads_and_sets_crosswind_parameters_via_the_autopilot(rig: Rig) -> None:
    from mavsdk.plugins.param import ParamError, ParamResult

    async def run() -> tuple[dict[str, float], float, float, Any]:
        async with Gcs(rig.tcp_port) as prm:
            listed = await _guard(prm.get_all_params())
            values = {p.name: p.value for p in listed.float_params}
            assert listed.int_params == []  # all of crosswind's parameters are REAL32
            window = await _guard(prm.get_param_float("CW_WIN_LAT"))
            await _guard(prm.set_param_float("CW_WIN_LAT", 7.5))
            after = await _guard(prm.get_param_float("CW_WIN_LAT"))
            # The autopilot's parameters are not served by 191: a name only the plant has.
            with pytest.raises(ParamError) as unknown:
                await _guard(prm.get_param_float("NAVL1_PERIOD"))
            return values, window, after, unknown.value.result

    values, window, after, unknown = asyncio.run(run())
    # 191's answer (PARAM_ERROR DOES_NOT_EXIST), not a timeout or a lost connection.
    assert unknown == ParamResult.DOES_NOT_EXIST
    # The whole schema and nothing else, at the defaults of the configuration files
    # (paper_table6.yaml: lateral window 6 m; aircraft.yaml: bank 20 deg).
    assert values == _expected_defaults(rig)
    assert (values["CW_BANK_MAX"], values["CW_MAX_ATTEMPT"]) == (20.0, 3.0)
    assert (window, after) == (6.0, 7.5)
    # Persisted at once by the daemon, in its store.
    assert ParamStore(rig.state_dir / "params.json").load()["CW_WIN_LAT"] == 7.5


def test_out_of_range_set_is_refused_and_the_old_value_stays(rig: Rig) -> None:
    from mavsdk.plugins.param import ParamError, ParamResult

    async def run() -> tuple[Any, Any, float, float, list[str]]:
        gcs = Gcs(rig.tcp_port)
        async with gcs as prm:
            with pytest.raises(ParamError) as refused:
                await _guard(prm.set_param_float("CW_BANK_MAX", 99.0))  # range 5 .. 45 deg
            bank = await _guard(prm.get_param_float("CW_BANK_MAX"))
            with pytest.raises(ParamError) as unknown:
                await _guard(prm.set_param_float("CW_NO_SUCH", 1.0))
            timeout = await _guard(prm.get_param_float("CW_TLM_TIMEOUT"))
            return refused.value.result, unknown.value.result, bank, timeout, gcs.log

    result, unknown, bank, timeout, log = asyncio.run(run())
    assert result == ParamResult.VALUE_OUT_OF_RANGE  # from the server's PARAM_ERROR
    assert unknown == ParamResult.DOES_NOT_EXIST  # ditto: not a timeout
    # The refusal completed the set at once: no retransmitted PARAM_SET, whose late answer
    # would fail the next get of the same name (params.ParamServer._report).
    assert not [line for line in log if "sending again" in line], log
    assert (bank, timeout) == (20.0, 2.0)
    stored = ParamStore(rig.state_dir / "params.json").load()
    assert stored.get("CW_BANK_MAX", 20.0) == 20.0
    assert "CW_NO_SUCH" not in stored


def test_values_set_over_mavlink_survive_a_daemon_restart(rig: Rig) -> None:
    async def set_values() -> None:
        async with Gcs(rig.tcp_port) as prm:
            await _guard(prm.set_param_float("CW_VF_KLINE", 0.07))
            await _guard(prm.set_param_float("CW_HANDBACK", 2.0))  # RTL

    async def read_values() -> tuple[float, float, float]:
        async with Gcs(rig.tcp_port) as prm:
            return (await _guard(prm.get_param_float("CW_VF_KLINE")),
                    await _guard(prm.get_param_float("CW_HANDBACK")),
                    await _guard(prm.get_param_float("CW_WIN_HGT")))

    asyncio.run(set_values())
    assert rig.stop_daemon() == 0  # SIGTERM: an orderly stop
    rig.start_daemon()
    kline, handback, height = asyncio.run(read_values())
    assert (kline, handback, height) == (float32(0.07), 2.0, 4.0)
    # ... and `crosswind params export` sees the same store.
    assert load_context(rig.config).values["CW_VF_KLINE"] == float32(0.07)
