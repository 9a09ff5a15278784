"""LandingSpec: Table 6 loaded from YAML, field-path errors, geometry rules, spec_from_runway."""

from __future__ import annotations

import copy
import math
import pathlib
from typing import Any

import pytest
import yaml

from crosswind.guidance.landing.pattern import PatternMode, build_pattern
from crosswind.guidance.landing.spec import (
    PAPER_OFFSETS,
    AircraftLimits,
    FlareSpec,
    SpecError,
    WindowLimits,
    runway_to_ned,
    spec_from_runway,
)
from crosswind.guidance.landing.spec_mapping import (
    limits_from_mapping,
    options_from_mapping,
    spec_from_mapping,
    unknown_fields,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
TABLE6 = ROOT / "config" / "landing" / "paper_table6.yaml"


@pytest.fixture
def raw() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(TABLE6.read_text())
    return data


def test_table6_positions_are_local_ned_about_the_runway_datum(raw: dict[str, Any]) -> None:
    spec = spec_from_mapping(raw)
    assert spec.wp("A").position_ned == (0.0, 0.0, -30.0)  # 580 m AMSL, runway 550 m
    assert spec.wp("D").position_ned == (-100.0, 250.0, -50.0)
    assert spec.wp("J").position_ned == (400.0, 0.0, -0.0)
    assert spec.wp("H").airspeed_mps == 9.5
    assert spec.runway_alt_amsl_m == 550.0
    assert spec.max_attempts == 3


def test_table6_derived_lengths_and_glide_angles(raw: dict[str, Any]) -> None:
    spec = spec_from_mapping(raw)
    assert spec.l_de_m == pytest.approx(250.0)
    assert spec.h_ef_m == pytest.approx(20.0)
    # F (580 m) -> G (565 m) over 130 m; G -> H (560 m) over 70 m.
    assert spec.gamma_app_rad == pytest.approx(math.atan(15.0 / 130.0))
    assert spec.gamma_sapp_rad == pytest.approx(math.atan(5.0 / 70.0))
    assert abs(spec.gamma_app_rad) > abs(spec.gamma_sapp_rad)


def test_non_numeric_altitude_names_the_field_path_and_value(raw: dict[str, Any]) -> None:
    raw["waypoints"]["G"]["alt_amsl_m"] = "abc"
    with pytest.raises(SpecError, match=r"^waypoints\.G\.alt_amsl_m: must be finite, got 'abc'$"):
        spec_from_mapping(raw)


def test_nan_airspeed_is_refused_with_its_path(raw: dict[str, Any]) -> None:
    raw["waypoints"]["C"]["airspeed_mps"] = float("nan")
    with pytest.raises(SpecError, match=r"waypoints\.C\.airspeed_mps: must be finite, got nan"):
        spec_from_mapping(raw)


def test_missing_waypoint_and_unknown_waypoint(raw: dict[str, Any]) -> None:
    missing = copy.deepcopy(raw)
    del missing["waypoints"]["E"]
    with pytest.raises(SpecError, match=r"waypoints\.E: required field is missing"):
        spec_from_mapping(missing)
    raw["waypoints"]["K"] = dict(raw["waypoints"]["J"])
    with pytest.raises(SpecError, match=r"waypoints\.K: unknown waypoint"):
        spec_from_mapping(raw)


def test_glide_waypoints_out_of_order_are_refused(raw: dict[str, Any]) -> None:
    raw["waypoints"]["H"]["north_m"] = 170.0  # H before G along the runway heading
    with pytest.raises(SpecError, match=r"waypoints\.H: must be past G along the runway heading"):
        spec_from_mapping(raw)


def test_glide_waypoint_off_the_centreline_is_refused(raw: dict[str, Any]) -> None:
    raw["waypoints"]["G"]["east_m"] = 5.0
    with pytest.raises(SpecError, match=r"waypoints\.G: must lie on the runway centreline.*5\.0 m"):
        spec_from_mapping(raw)


def test_runway_that_does_not_contain_the_touchdown_area(raw: dict[str, Any]) -> None:
    raw["runway"]["threshold_north_m"] = 100.0
    raw["runway"]["length_m"] = 150.0  # runway 100..250 m: I at 300 m is beyond its end
    with pytest.raises(SpecError, match=r"waypoints\.I: must be on the runway.*200\.0 m past"):
        spec_from_mapping(raw)


def test_climb_on_the_glide_is_refused(raw: dict[str, Any]) -> None:
    raw["waypoints"]["H"]["alt_amsl_m"] = 570.0  # above G (565 m)
    with pytest.raises(SpecError, match=r"waypoints\.H\.altitude: must not be above G"):
        spec_from_mapping(raw)


def test_origin_datum_must_be_the_runway(raw: dict[str, Any]) -> None:
    raw["origin"]["alt_amsl_m"] = 540.0
    with pytest.raises(SpecError, match=r"origin\.alt_amsl_m: must equal runway\.alt_amsl_m"):
        spec_from_mapping(raw)


def test_flare_gain_without_touchdown_is_refused_naming_eq22(raw: dict[str, Any]) -> None:
    # (1 - 0.8) * 10 m - 3 m < 0: eq. (22) gives a non-positive flare angle.
    raw["flare"]["gain"] = 0.8
    with pytest.raises(SpecError, match=r"flare\.gain: eq\. \(22\) gives gamma_flare = .* <= 0"):
        spec_from_mapping(raw)


def test_flare_gain_outside_unit_interval(raw: dict[str, Any]) -> None:
    raw["flare"]["gain"] = 1.5
    with pytest.raises(SpecError, match=r"flare\.gain: must be within \(0, 1\)"):
        spec_from_mapping(raw)


def test_max_attempts_must_be_a_positive_integer(raw: dict[str, Any]) -> None:
    raw["max_attempts"] = 0
    with pytest.raises(SpecError, match=r"max_attempts: must be an integer >= 1, got 0"):
        spec_from_mapping(raw)


def test_options_default_when_absent_and_refuse_a_section_that_is_not_a_mapping() -> None:
    assert options_from_mapping({}) == (WindowLimits(), FlareSpec(), 3)
    assert options_from_mapping({"flare": {"gain": 0.4}})[1] == FlareSpec(gain=0.4)
    for key, value in (("window", [1, 2]), ("window", "lateral_m"), ("flare", 5)):
        with pytest.raises(SpecError, match=rf"^{key}: must be a mapping, got "):
            options_from_mapping({key: value})


def test_unknown_keys_are_all_reported_with_their_path(raw: dict[str, Any]) -> None:
    assert unknown_fields(raw) == []
    raw["window"]["lateral"] = 1.0
    raw["waypoints"]["G"]["airspeed"] = 3
    raw["waypont"] = {name: {"north_m": 0.0} for name in "ABCDEFGHIJ"}
    with pytest.raises(SpecError) as err:
        spec_from_mapping(raw)
    lines = str(err.value).splitlines()
    assert [line.split(":")[0] for line in lines] == ["waypont", "waypoints.G.airspeed",
                                                      "window.lateral"]
    assert len(lines[0]) < 200  # a long value is cut short
    assert lines[1] == ("waypoints.G.airspeed: unknown field, got 3 (known: airspeed_mps, "
                        "alt_amsl_m, east_m, north_m)")


def test_unknown_aircraft_key_is_refused() -> None:
    with pytest.raises(SpecError, match=r"^max_bank_dg: unknown field, got 45 \(known: "):
        limits_from_mapping({"max_bank_dg": 45})


def test_aircraft_yaml_limits_in_radians() -> None:
    limits = limits_from_mapping(yaml.safe_load((ROOT / "config" / "aircraft.yaml").read_text()))
    assert limits.max_bank_rad == pytest.approx(math.radians(20.0))
    assert limits.max_wind_mps == 8.0
    assert limits.min_turn_radius_m == 40.0
    with pytest.raises(SpecError, match=r"max_bank: must be within \(0, 80\) deg"):
        limits_from_mapping({"max_bank_deg": 85.0})


def test_runway_to_ned_rotates_offsets_by_the_heading() -> None:
    # Heading 90 deg (runway towards east): along -> east, right -> south.
    n, e = runway_to_ned((10.0, 20.0), math.radians(90.0), 100.0, 30.0)
    assert (n, e) == pytest.approx((10.0 - 30.0, 20.0 + 100.0))


def test_runway_frame_on_the_shipped_runway_places_table6_as_the_shipped_file(
        raw: dict[str, Any]) -> None:
    # A `frame: runway` file naming paper_table6.yaml's own runway (threshold X 150 m, 300 m
    # long) must fly the shipped pattern: G 30 m past the threshold, J 50 m before the end
    # (the rollout after the real touchdown needs that room, docs/operations.md section 4).
    table = spec_from_mapping(raw)
    rw = table.runway
    placed = spec_from_runway(rw.threshold_ne, rw.heading_rad, length_m=rw.length_m,
                              width_m=rw.width_m, runway_alt_amsl_m=550.0)
    for a, b in zip(table.waypoints, placed.waypoints, strict=True):
        assert a.position_ned == pytest.approx(b.position_ned), a.name
        assert a.airspeed_mps == b.airspeed_mps
    assert placed.runway.along_m(placed.wp("J").position_ned) == pytest.approx(250.0)
    touchdown = table.flare_profile().touchdown_ned
    assert placed.flare_profile().touchdown_ned == pytest.approx(touchdown)


def test_pattern_from_a_rotated_runway_has_the_same_geometry() -> None:
    limits = AircraftLimits()
    base = build_pattern(spec_from_runway((0.0, 0.0), 0.0), limits, PatternMode.AUTO)
    rotated = build_pattern(spec_from_runway((-500.0, 1200.0), math.radians(137.0)), limits,
                            PatternMode.AUTO)
    assert rotated.case == base.case
    assert rotated.radius_m == pytest.approx(base.radius_m)
    assert [s.length_m for s in rotated.segments] == pytest.approx(
        [s.length_m for s in base.segments])
    # The runway-heading rotation moves B 150 m along 137 deg from the threshold.
    b = rotated.spec.wp("B").position_ned
    assert b[:2] == pytest.approx((-500.0 + 150.0 * math.cos(math.radians(137.0)),
                                   1200.0 + 150.0 * math.sin(math.radians(137.0))))


def test_left_hand_pattern_mirrors_the_turns() -> None:
    right = build_pattern(spec_from_runway((0.0, 0.0), 0.0), AircraftLimits(), PatternMode.LL)
    left = build_pattern(spec_from_runway((0.0, 0.0), 0.0, side=-1), AircraftLimits(),
                         PatternMode.LL)
    dirs_r = [leg.primitive.direction for leg in right.legs if hasattr(leg.primitive, "radius_m")]
    dirs_l = [leg.primitive.direction for leg in left.legs if hasattr(leg.primitive, "radius_m")]
    assert dirs_r == [1, 1, 1, 1]  # B, C, D, E: clockwise (right-hand) turns
    assert dirs_l == [-1, -1, -1, -1]


def test_spec_from_runway_needs_every_offset() -> None:
    offsets = dict(PAPER_OFFSETS)
    del offsets["C"]
    with pytest.raises(SpecError, match=r"offsets\.C: required waypoint offset is missing"):
        spec_from_runway((0.0, 0.0), 0.0, offsets=offsets)
