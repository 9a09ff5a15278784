"""Setpoint encoding to ArduPlane GUIDED_CHANGE_* commands."""

from __future__ import annotations

import math

import pytest

from crosswind.service.setpoints import (
    MAV_CMD_GUIDED_CHANGE_ALTITUDE as ALT,
)
from crosswind.service.setpoints import (
    MAV_CMD_GUIDED_CHANGE_HEADING as HDG,
)
from crosswind.service.setpoints import (
    MAV_CMD_GUIDED_CHANGE_SPEED as SPD,
)
from crosswind.service.setpoints import (
    AltitudeFrame,
    EncoderConfig,
    SetpointEncoder,
    accel_limit_for_bank,
    altitude_to_wire,
    course_to_wire_deg,
)


def _enc(frame: AltitudeFrame = AltitudeFrame.RELATIVE) -> SetpointEncoder:
    cfg = EncoderConfig(altitude_frame=frame)
    return SetpointEncoder(cfg, datum_amsl_m=550.0, home_amsl_m=548.0)


def test_course_just_below_north_never_reaches_360_on_the_wire() -> None:
    assert course_to_wire_deg(-1e-9) == 0.0
    assert course_to_wire_deg(math.radians(-90)) == pytest.approx(270.0)
    assert course_to_wire_deg(math.radians(725)) == pytest.approx(5.0)


def test_altitude_zero_and_minus_one_are_nudged_because_arduplane_denies_them() -> None:
    assert altitude_to_wire(0.0) == pytest.approx(0.01)
    assert altitude_to_wire(-1.0) == pytest.approx(-0.99)
    assert altitude_to_wire(12.3) == 12.3


def test_accel_limit_of_20_deg_bank_is_g_tan_20() -> None:
    assert accel_limit_for_bank(math.radians(20)) == pytest.approx(9.80665 * 0.36397, rel=1e-4)
    with pytest.raises(ValueError, match="max_bank_rad"):
        accel_limit_for_bank(0.0)


def test_first_update_sends_all_three_with_relative_altitude_above_home() -> None:
    cmds = _enc().encode(0.0, math.radians(90), 30.0, 13.0, math.radians(20))
    by_id = {c.command: c for c in cmds}
    assert set(by_id) == {HDG, ALT, SPD}
    assert by_id[HDG].param1 == 0 and by_id[HDG].param2 == pytest.approx(90.0)
    assert by_id[HDG].param3 > 0
    assert by_id[ALT].frame == 3 and by_id[ALT].z == pytest.approx(32.0)  # 30 + 550 - 548
    assert by_id[ALT].param3 == 0.0  # no rate limit: see module docstring
    assert by_id[SPD].param1 == 0 and by_id[SPD].param2 == 13.0


def test_amsl_frame_sends_datum_plus_altitude() -> None:
    cmds = _enc(AltitudeFrame.AMSL).encode(0.0, 0.0, 30.0, 13.0, 0.3)
    alt = next(c for c in cmds if c.command == ALT)
    assert alt.frame == 0 and alt.z == pytest.approx(580.0)


def test_steady_setpoint_is_quiet_until_the_keepalive() -> None:
    enc = _enc()
    enc.encode(0.0, 0.1, 30.0, 13.0, 0.3)
    assert enc.encode(0.5, 0.1 + math.radians(0.2), 30.1, 13.05, 0.3) == []
    assert {c.command for c in enc.encode(1.0, 0.1, 30.0, 13.0, 0.3)} == {HDG, ALT, SPD}


def test_a_clock_that_goes_back_resends_everything() -> None:
    # An autopilot reboot restarts time_boot_ms: the keep-alive must not wait for the old time.
    enc = _enc()
    enc.encode(500.0, 0.1, 30.0, 13.0, 0.3)
    assert {c.command for c in enc.encode(2.0, 0.1, 30.0, 13.0, 0.3)} == {HDG, ALT, SPD}
    assert enc.encode(2.5, 0.1, 30.0, 13.0, 0.3) == []


def test_change_beyond_deadband_is_sent_at_once_even_across_north() -> None:
    enc = _enc()
    enc.encode(0.0, math.radians(359.8), 30.0, 13.0, 0.3)
    assert enc.encode(0.1, math.radians(0.1), 30.0, 13.0, 0.3) == []  # 0.3 deg across north
    sent = enc.encode(0.2, math.radians(2.0), 31.0, 13.0, 0.3)
    assert {c.command for c in sent} == {HDG, ALT}


def test_airspeed_is_clamped_to_the_autopilot_limits() -> None:
    cmds = _enc().encode(0.0, 0.0, 30.0, 3.0, 0.3)
    assert next(c for c in cmds if c.command == SPD).param2 == 7.0


def test_non_finite_setpoint_is_refused_before_anything_is_sent() -> None:
    with pytest.raises(ValueError, match="course_rad must be finite"):
        _enc().encode(0.0, float("nan"), 30.0, 13.0, 0.3)
