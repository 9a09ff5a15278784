"""Telemetry -> AircraftState, and the gates that keep bad telemetry out of the guidance."""

from __future__ import annotations

import math
from types import SimpleNamespace as M

import pytest

from crosswind.service.geodesy import LocalFrame
from crosswind.service.telemetry import TelemetryAssembler

FRAME = LocalFrame(40.0, 100.0, 550.0)


def _gpi(t_ms: int, north: float, east: float, alt_amsl: float, vn=13.0, ve=0.0, vd=0.0):
    lat, lon, alt = FRAME.to_geodetic(north, east, -(alt_amsl - 550.0))
    return M(time_boot_ms=t_ms, lat=round(lat * 1e7), lon=round(lon * 1e7), alt=round(alt * 1000),
             relative_alt=0, vx=round(vn * 100), vy=round(ve * 100), vz=round(vd * 100), hdg=0)


def _ready() -> TelemetryAssembler:
    a = TelemetryAssembler(FRAME)
    a.on_vfr_hud(M(airspeed=12.5))
    a.on_attitude(M(roll=0.1, pitch=0.02, yaw=0.3))
    return a


def test_position_maps_to_the_local_frame_with_altitude_above_the_datum() -> None:
    s = _ready().on_global_position_int(_gpi(1000, 120.0, -40.0, 580.0, ve=1.0))
    assert s is not None
    assert s.position_ned == pytest.approx((120.0, -40.0, -30.0), abs=0.02)
    assert s.altitude_m == pytest.approx(30.0, abs=0.02)
    assert s.airspeed_mps == 12.5 and s.roll_rad == 0.1 and s.time_s == 1.0
    assert s.course_rad == pytest.approx(math.atan2(1.0, 13.0), abs=1e-3)


def test_no_state_before_airspeed_is_known() -> None:
    a = TelemetryAssembler(FRAME)
    assert a.on_global_position_int(_gpi(0, 0, 0, 580)) is None
    assert a.rejected["no airspeed yet"] == 1


def test_position_jump_is_rejected_and_the_track_continues() -> None:
    a = _ready()
    assert a.on_global_position_int(_gpi(1000, 0.0, 0.0, 580.0)) is not None
    assert a.on_global_position_int(_gpi(1100, 500.0, 0.0, 580.0)) is None  # 500 m in 0.1 s
    assert a.rejected["position jump"] == 1
    assert a.on_global_position_int(_gpi(1200, 2.6, 0.0, 580.0)) is not None


def test_implausible_velocity_and_missing_fix_are_rejected() -> None:
    a = _ready()
    assert a.on_global_position_int(_gpi(1000, 0, 0, 580, vn=120.0)) is None
    no_fix = M(time_boot_ms=0, lat=0, lon=0, alt=0, vx=0, vy=0, vz=0)
    assert a.on_global_position_int(no_fix) is None
    assert a.rejected["velocity implausible"] == 1 and a.rejected["no position fix"] == 1


def test_non_finite_attitude_and_airspeed_keep_the_previous_values() -> None:
    a = _ready()
    a.on_attitude(M(roll=float("nan"), pitch=0.0, yaw=0.0))
    a.on_vfr_hud(M(airspeed=float("inf")))
    assert a.roll_rad == 0.1 and a.airspeed_mps == 12.5
    assert a.rejected["attitude non-finite"] == 1 and a.rejected["airspeed implausible"] == 1


def test_wind_from_the_west_blows_east() -> None:
    a = _ready()
    a.on_wind(M(direction=270.0, speed=3.0, speed_z=0.0))
    assert a.wind_ned == pytest.approx((0.0, 3.0, 0.0), abs=1e-9)


@pytest.mark.parametrize("airspeed", [80.0, 90.0, 1e30, -0.5, -5.0])
def test_airspeed_outside_0_to_80_is_rejected_and_the_last_good_value_kept(
        airspeed: float) -> None:
    a = _ready()  # 12.5 m/s
    a.on_vfr_hud(M(airspeed=airspeed))
    assert a.airspeed_mps == 12.5
    assert a.rejected["airspeed implausible"] == 1
    s = a.on_global_position_int(_gpi(1000, 0.0, 0.0, 580.0))
    assert s is not None and s.airspeed_mps == 12.5  # steered on the last good value


@pytest.mark.parametrize("airspeed", [0.0, 79.5])
def test_airspeed_within_0_to_80_is_taken(airspeed: float) -> None:
    a = _ready()
    a.on_vfr_hud(M(airspeed=airspeed))
    assert a.airspeed_mps == airspeed and not a.rejected


@pytest.mark.parametrize(("direction", "speed", "speed_z"), [
    (90.0, math.nan, 0.0), (math.nan, 3.0, 0.0), (90.0, math.inf, 0.0), (math.inf, 3.0, 0.0),
    (90.0, 60.0, 0.0), (90.0, 75.0, 0.0), (90.0, -1.0, 0.0),
    (90.0, 3.0, math.nan), (90.0, 3.0, 70.0),
])
def test_implausible_wind_leaves_the_last_wind_unchanged_and_is_counted(
        direction: float, speed: float, speed_z: float) -> None:
    a = _ready()
    a.on_wind(M(direction=direction, speed=speed, speed_z=speed_z))
    assert a.wind_ned is None  # none taken before any good WIND
    a.on_wind(M(direction=270.0, speed=3.0, speed_z=0.0))
    a.on_wind(M(direction=direction, speed=speed, speed_z=speed_z))
    assert a.wind_ned == pytest.approx((0.0, 3.0, 0.0), abs=1e-9)
    assert a.rejected["wind implausible"] == 2


def test_wind_just_below_60_mps_is_taken() -> None:
    a = _ready()
    a.on_wind(M(direction=0.0, speed=59.5, speed_z=0.5))
    assert a.wind_ned == pytest.approx((-59.5, 0.0, -0.5), abs=1e-9)  # from the north


def _range(t_ms: int, cm: int, orientation: int = 25, quality: int = 0):
    return M(time_boot_ms=t_ms, min_distance=10, max_distance=2000, current_distance=cm,
             orientation=orientation, signal_quality=quality)


def test_a_downward_rangefinder_gives_the_tilt_corrected_height_while_fresh() -> None:
    a = _ready()  # roll 0.1, pitch 0.02 rad
    assert a.on_global_position_int(_gpi(1000, 0, 0, 555)).range_height_m is None
    a.on_distance_sensor(_range(1000, 500))
    s = a.on_global_position_int(_gpi(1100, 1.3, 0, 555))
    assert s.range_height_m == pytest.approx(5.0 * math.cos(0.1) * math.cos(0.02))
    # Older than RANGE_MAX_AGE_S (0.5 s): no longer used.
    assert a.on_global_position_int(_gpi(1600, 7.8, 0, 555)).range_height_m is None
    # A return stamped a little after the position (sent after the estimate) still counts.
    a.on_distance_sensor(_range(1720, 400))
    s = a.on_global_position_int(_gpi(1700, 10.4, 0, 555))
    assert s.range_height_m == pytest.approx(4.0 * math.cos(0.1) * math.cos(0.02))


@pytest.mark.parametrize("reading", [
    _range(1000, 2001),  # beyond its own max: no return
    _range(1000, 5),  # below its min
    _range(1000, 500, quality=1),  # flagged invalid
])
def test_a_rangefinder_without_a_valid_return_gives_no_height(reading) -> None:
    a = _ready()
    a.on_distance_sensor(_range(900, 500))
    a.on_distance_sensor(reading)
    assert a.on_global_position_int(_gpi(1100, 0, 0, 555)).range_height_m is None


def test_a_forward_facing_distance_sensor_is_not_a_height() -> None:
    a = _ready()
    a.on_distance_sensor(_range(1000, 500, orientation=0))
    assert a.on_global_position_int(_gpi(1100, 0, 0, 555)).range_height_m is None


def test_a_duplicate_or_reordered_fix_is_not_a_new_state() -> None:
    # The same GLOBAL_POSITION_INT over two routes (or one overtaken on the way) must not move
    # the guidance back in time: the wind filter, for one, restarts on a clock that does not
    # advance, and a late fix steered on is an old position.
    a = _ready()
    assert a.on_global_position_int(_gpi(1000, 0.0, 0.0, 580.0)).time_s == 1.0
    assert a.on_global_position_int(_gpi(1050, 0.65, 0.0, 580.0)).time_s == 1.05
    assert a.on_global_position_int(_gpi(1050, 0.65, 0.0, 580.0)) is None  # duplicate
    assert a.on_global_position_int(_gpi(1000, 0.0, 0.0, 580.0)) is None  # overtaken
    assert a.rejected["position not newer"] == 2
    assert a.last is not None and a.last.time_s == 1.05
    assert a.on_global_position_int(_gpi(1100, 1.3, 0.0, 580.0)).time_s == 1.1


def test_a_duplicate_fix_leaves_the_wind_estimate_standing() -> None:
    from crosswind.guidance.wind import WindTracker

    a, wind = _ready(), WindTracker()
    for k in range(40):  # 2 s at 20 Hz, each fix sent twice (two routes to the autopilot)
        for _ in range(2):
            s = a.on_global_position_int(_gpi(1000 + 50 * k, 0.65 * k, 0.0, 580.0))
            if s is not None:
                wind.update(s)
    assert wind.filter.samples == 40


def test_time_boot_ms_restarting_starts_a_new_track() -> None:
    # An autopilot reboot (or the 49.7-day wrap of time_boot_ms): a step back larger than any
    # reordering is a new time base, not a stale fix; the track starts again.
    a = _ready()
    assert a.on_global_position_int(_gpi(600_000, 0.0, 0.0, 580.0)) is not None
    s = a.on_global_position_int(_gpi(1500, 3.0, 0.0, 580.0))
    assert s is not None and s.time_s == 1.5
    assert a.time_restarts == 1


@pytest.mark.parametrize("north_m", [400.0, 2000.0, 5000.0])
def test_altitude_is_the_height_above_the_runway_amsl_not_above_the_tangent_plane(
        north_m: float) -> None:
    # The autopilot reports and flies AMSL, the runway is level at its AMSL altitude, and the
    # pattern's heights are AMSL minus the runway's: a fix at the runway's AMSL altitude is at
    # height 0 however far from the origin (the tangent plane falls away by d^2 / 2R: 31 cm
    # at 2 km, 2 m at 5 km).
    lat, lon, _ = FRAME.to_geodetic(north_m, 0.0, 0.0)
    fix = M(time_boot_ms=1000, lat=round(lat * 1e7), lon=round(lon * 1e7), alt=553_000,
            relative_alt=0, vx=1300, vy=0, vz=0, hdg=0)
    s = _ready().on_global_position_int(fix)
    assert s is not None
    assert s.altitude_m == pytest.approx(3.0, abs=1e-6)
    assert s.position_ned[:2] == pytest.approx((north_m, 0.0), abs=0.02)


def test_a_time_restart_is_told_once_with_both_times() -> None:
    a, told = _ready(), []
    a.on_time_restart = told.append
    a.on_global_position_int(_gpi(600_000, 0.0, 0.0, 580.0))
    a.on_global_position_int(_gpi(1500, 3.0, 0.0, 580.0))
    a.on_global_position_int(_gpi(1550, 3.65, 0.0, 580.0))
    assert told == ["position time_boot_ms went back from 600000 to 1500"]
