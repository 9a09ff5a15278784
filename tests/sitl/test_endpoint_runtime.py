"""Real-time pacing (on a fake clock: no timed assertions) and the CLI's argument rules."""

from __future__ import annotations

import asyncio
import math

import pytest

from crosswind_sitl.cli import (
    CliError,
    build_parser,
    config_overrides,
    join_negative_lists,
    main,
)

from .test_endpoint_fakes import make_endpoint


def _paced_steps(speedup: float, late_s: float, wall_s: float,
                 stall_at: float | None = None) -> tuple[int, float]:
    """Run ``run_paced`` on a fake clock whose every wake-up is ``late_s`` late, with one 1 s
    stall (a busy machine) at ``stall_at``; returns (steps run, final clock)."""
    ep, sim = make_endpoint()
    now = 0.0
    stall_pending = stall_at is not None
    stop = asyncio.Event()

    async def sleep(delay: float) -> None:
        nonlocal now, stall_pending
        now += delay + late_s
        if stall_pending and stall_at is not None and now >= stall_at:
            now += 1.0
            stall_pending = False
        if now >= wall_s:
            stop.set()

    asyncio.run(ep.run_paced(stop, speedup, clock=lambda: now, sleep=sleep))
    return sim.steps, now


def test_pacing_is_anchored_so_late_wakeups_do_not_drift() -> None:
    # 5x with dt 0.02 s: one step per 4 ms of wall time. Every wake-up is 0.7 ms late; a
    # sleep(dt) loop would lose 15 % (2 127 steps in 10 s); the anchored schedule runs the
    # 10 s x 5 / 0.02 = 2 500 steps due (the last wake-up lands a little past 10 s).
    steps, _ = _paced_steps(5.0, 0.0007, 10.0)
    assert 2499 <= steps <= 2501


def test_pacing_catches_up_after_a_stall() -> None:
    steps, _ = _paced_steps(2.0, 0.0, 5.0, stall_at=2.0)
    # 5 s at 2x = 500 steps of 0.02 s: the 100 steps due in the stalled second are run late.
    assert 499 <= steps <= 501


@pytest.mark.parametrize("speedup", [0.0, -1.0, math.inf, math.nan])
def test_pacing_refuses_a_speedup_that_is_not_finite_and_positive(speedup: float) -> None:
    ep, _ = make_endpoint()
    with pytest.raises(ValueError, match=f"speedup={speedup}: must be a finite number > 0"):
        asyncio.run(ep.run_paced(asyncio.Event(), speedup))


def test_home_and_airborne_become_config_overrides() -> None:
    argv = join_negative_lists(["--home", "-35.36,149.16,584", "--airborne", "100,-50,40,270,14"])
    assert argv[0] == "--home=-35.36,149.16,584"  # a southern latitude is not an option
    args = build_parser().parse_args(argv)
    assert config_overrides(args) == {
        "home": {"lat_deg": -35.36, "lon_deg": 149.16, "alt_amsl_m": 584.0},
        "initial": {"on_ground": False, "position_ned": [100.0, -50.0, -40.0],
                    "course_deg": 270.0, "airspeed_mps": 14.0}}


@pytest.mark.parametrize(("argv", "rule"), [
    (["--home", "1,2"], "--home '1,2': must be LAT,LON,ALT"),
    (["--airborne", "1,2,x,4,5"], "numbers"),
    (["--airborne", "0,0,-5,0,13"], "ALT must be > 0"),
])
def test_bad_option_values_name_the_option_and_the_rule(argv: list[str], rule: str) -> None:
    with pytest.raises(CliError, match=rule.replace("(", r"\(")):
        config_overrides(build_parser().parse_args(argv))


def test_cli_reports_a_bad_endpoint_and_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--endpoint", "serial:/dev/ttyUSB0:57600"]) == 2
    assert "SCHEME:HOST:PORT" in capsys.readouterr().err


def test_cli_reports_a_bad_wind_and_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--wind", "-3,90", "--endpoint", "tcp:127.0.0.1:0"]) == 2
    assert "--wind '-3,90'" in capsys.readouterr().err
