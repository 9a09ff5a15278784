"""The in-process Simulator: configuration, step order, determinism, wind, GPS loss, geodesy."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest

from crosswind_sitl.params import SitlConfigError
from crosswind_sitl.simulator import SimConfig, Simulator, load_documents, merge_overrides
from crosswind_sitl.types import EstimatedState, TruthState

CONFIG = Path(__file__).resolve().parents[2] / "config" / "sitl"
CALM = {"wind": {"speed_mps": 0.0, "turbulence": False}}


def load(overrides: Mapping[str, Any] | None = None) -> SimConfig:
    return SimConfig.load(CONFIG, overrides)


# ---------------------------------------------------------------- configuration


def test_default_config_loads_home_dt_and_every_section() -> None:
    cfg = load()
    assert (cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_amsl_m) == (34.2466, 108.91, 550.0)
    assert cfg.physics_dt_s == 0.02
    assert cfg.sensors.gps.rate_hz == 5.0
    assert cfg.estimator.gps_delay_s == cfg.sensors.gps.latency_s
    assert not cfg.initial.on_ground and cfg.initial.position_ned == (0.0, 0.0, -30.0)


def test_overrides_merge_into_nested_sections() -> None:
    cfg = load({"sensors": {"gps": {"rate_hz": 10}}, "physics_dt_s": 0.01,
                "initial": {"airspeed_mps": 12.0}})
    assert cfg.sensors.gps.rate_hz == 10.0
    assert cfg.sensors.gps.latency_s == 0.15  # the rest of the section is kept
    assert cfg.physics_dt_s == 0.01
    assert cfg.initial.airspeed_mps == 12.0


def test_new_keys_may_add_what_the_files_leave_at_default_and_the_loader_still_checks() -> None:
    doc = load_documents(CONFIG)
    assert "GUIDED_D" not in doc["autopilot"]["params"]
    with pytest.raises(SitlConfigError, match=r"autopilot\.params\.GUIDED_D: unknown key"):
        merge_overrides(doc, {"autopilot": {"params": {"GUIDED_D": 1000.0}}})
    merged = merge_overrides(doc, {"autopilot": {"params": {"GUIDED_D": 1000.0}}},
                             new_keys=True)
    assert SimConfig.from_mapping(merged).autopilot["GUIDED_D"] == 1000.0
    assert "GUIDED_D" not in doc["autopilot"]["params"]  # the input is not changed
    with pytest.raises(SitlConfigError, match="unknown autopilot parameter 'GUIDED_X'"):
        SimConfig.from_mapping(merge_overrides(doc, {"autopilot": {"params": {"GUIDED_X": 1}}},
                                               new_keys=True))


@pytest.mark.parametrize(("overrides", "message"), [
    ({"sensors": {"gps": {"rte_hz": 10}}}, r"overrides: sensors\.gps\.rte_hz: unknown key"),
    ({"sensor": {}}, r"overrides: sensor: unknown key"),
    ({"sensors": {"gps": 5}}, r"overrides: sensors\.gps: is a mapping"),
    ({"physics_dt_s": 0.5}, r"physics_dt_s: must be a number in \[0.001, 0.05\]"),
    ({"sensors": {"gps": {"rate_hz": -1}}}, r"sensors\.gps\.rate_hz: must be in \(0, 50\]"),
    ({"initial": {"position_ned": [0, 0, 10]}}, r"initial\.position_ned: down must be < 0"),
])
def test_bad_overrides_are_errors_naming_the_key_path(overrides: dict[str, Any],
                                                     message: str) -> None:
    with pytest.raises(SitlConfigError, match=message):
        load(overrides)


def test_airborne_start_below_the_stall_speed_has_no_trim() -> None:
    # Stall near 580 m: sqrt(2 m g / (rho S C_Lmax)) = sqrt(2 * 12 * 9.81 / (1.16 * 3 * 1.3)) = 7.2
    with pytest.raises(SitlConfigError, match=r"initial\.airspeed_mps: no level trim at 6 m/s"):
        Simulator(load({"initial": {"airspeed_mps": 6.0}}))


def test_unknown_initial_mode_is_refused_by_name() -> None:
    with pytest.raises(SitlConfigError, match=r"initial\.mode: unknown mode .CRUISE."):
        Simulator(load({"initial": {"mode": "CRUISE"}}))


# ---------------------------------------------------------------- stepping


def test_step_advances_truth_estimate_and_time_together() -> None:
    sim = Simulator(load(CALM))
    sim.step()
    assert sim.time_s == pytest.approx(0.02)
    assert sim.truth.time_s == sim.estimate.time_s == sim.time_s
    assert sim.readings is not None and sim.readings.time_s == sim.time_s
    sim.run_for(1.0)
    assert sim.time_s == pytest.approx(1.02)


def test_trimmed_airborne_start_has_no_transient() -> None:
    sim = Simulator(load(CALM))
    v0, alt0 = sim.truth.airspeed_mps, -sim.truth.position_ned[2]
    assert v0 == pytest.approx(13.0, abs=1e-6)
    worst_sink = worst_q = 0.0
    for _ in range(100):  # 2 s
        sim.step()
        worst_sink = max(worst_sink, abs(sim.truth.velocity_ned[2]))
        worst_q = max(worst_q, abs(sim.truth.omega_body[1]))
    # Trim means forces and moments balance: no pitch-up or sink in the first seconds.
    assert worst_sink < 0.3
    assert math.degrees(worst_q) < 1.0
    assert -sim.truth.position_ned[2] == pytest.approx(alt0, abs=0.5)
    assert sim.truth.airspeed_mps == pytest.approx(v0, abs=0.3)


def test_crosswind_start_crabs_so_the_ground_track_is_the_course() -> None:
    sim = Simulator(load({"wind": {"speed_mps": 3.0, "direction_from_deg": 270.0,
                                   "turbulence": False}}))
    vn, ve, _ = sim.truth.velocity_ned
    # Wind from the west blows east at 3 m/s; course north at 13 m/s airspeed:
    # ground speed sqrt(13^2 - 3^2) = 12.649 north, heading asin(3/13) = 13.3 deg left of north.
    assert vn == pytest.approx(math.sqrt(13**2 - 9), abs=1e-6)
    assert ve == pytest.approx(0.0, abs=1e-9)
    assert math.degrees(sim.truth.euler_rad[2]) == pytest.approx(-math.degrees(math.asin(3 / 13)),
                                                                abs=1e-6)
    assert sim.estimate.airspeed_mps == 13.0
    assert sim.estimate.wind_ned == pytest.approx((0.0, 3.0, 0.0), abs=1e-12)
    sim.step()  # the truth's air data are computed against the wind from the first step on
    assert sim.truth.beta_rad == pytest.approx(0.0, abs=1e-3)
    assert sim.truth.airspeed_mps == pytest.approx(13.0, abs=0.01)


def test_same_seed_same_run_other_seed_other_run() -> None:
    cfg = load({"wind": {"speed_mps": 3.0, "turbulence": True}})

    def run(seed: int) -> tuple[TruthState, EstimatedState]:
        sim = Simulator(cfg, seed)
        sim.run_for(10.0)
        return sim.truth, sim.estimate

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_set_wind_changes_the_steady_wind_seen_by_the_aircraft() -> None:
    sim = Simulator(load(CALM))
    sim.set_wind(5.0, 270.0)  # from the west: blowing east
    sim.step()
    assert sim.truth.wind_ned == pytest.approx((0.0, 5.0, 0.0), abs=1e-9)
    sim.set_wind(5.0, 270.0, turbulence=7.7)  # light turbulence: the wind now varies
    east: list[float] = []
    for _ in range(250):
        sim.step()
        east.append(sim.truth.wind_ned[1])
    assert max(east) - min(east) > 0.2
    sim.set_wind(5.0, 270.0, turbulence=0.0)
    sim.step()
    assert sim.truth.wind_ned == pytest.approx((0.0, 5.0, 0.0), abs=1e-9)


def test_gps_loss_in_flight_clears_gps_ok_and_recovery_sets_it() -> None:
    sim = Simulator(load(CALM))
    sim.run_for(2.0)
    assert sim.estimate.gps_ok
    sim.set_gps_enabled(False)
    sim.run_for(2.0)
    assert not sim.estimate.gps_ok
    sim.set_gps_enabled(True)
    sim.run_for(1.0)
    assert sim.estimate.gps_ok


def test_ground_start_off_the_runway_is_refused() -> None:
    # The runway of aircraft.yaml runs from N 150 m to N 450 m: home (0, 0) is short of it.
    with pytest.raises(SitlConfigError, match=r"initial\.position_ned: .* off the runway"):
        Simulator(load({**CALM, "initial": {"on_ground": True}}))


def test_ground_start_sits_on_the_runway_disarmed() -> None:
    sim = Simulator(load({**CALM, "initial": {"on_ground": True,
                                              "position_ned": [160.0, 0.0, 0.0]}}))
    assert not sim.autopilot.armed
    sim.run_for(3.0)
    assert sim.truth.on_ground and sim.estimate.on_ground
    assert not sim.truth.crashed
    assert math.hypot(*sim.truth.velocity_ned[:2]) < 0.1


def test_geodetic_of_home_and_of_a_point_one_km_north() -> None:
    sim = Simulator(load(CALM))
    lat, lon, alt = sim.geodetic(truth=True)
    assert (lat, lon) == pytest.approx((34.2466, 108.91), abs=1e-12)
    assert alt == pytest.approx(580.0, abs=1e-9)
    # WGS-84 meridional radius at 34.25 deg: a (1 - e^2) / (1 - e^2 sin^2)^1.5 = 6,355,190 m,
    # so 1 km north is 1000 / 6,355,190 rad = 0.0090157 deg.
    sim.run_for(1000.0 / 13.0 - 0.5)
    n = sim.truth.position_ned[0]
    lat1, _, _ = sim.geodetic(truth=True)
    assert (lat1 - lat) / n * 1000.0 == pytest.approx(0.0090157, rel=2e-4)
    elat, elon, _ = sim.geodetic()
    assert math.hypot((elat - lat1) * 111e3, (elon - sim.geodetic(truth=True)[1]) * 92e3) < 10.0


def test_closed_loop_estimation_errors_are_in_the_papers_range() -> None:
    sim = Simulator(load({"wind": {"speed_mps": 3.0, "direction_from_deg": 270.0}}), seed=2)
    alt: list[float] = []
    spd: list[float] = []
    lat: list[float] = []
    att: list[float] = []
    for _ in range(3000):  # 60 s
        sim.step()
        tr, e = sim.truth, sim.estimate
        alt.append(e.position_ned[2] - tr.position_ned[2])
        spd.append(e.airspeed_mps - tr.airspeed_mps)
        course = math.atan2(tr.velocity_ned[1], tr.velocity_ned[0])
        dn, de = (e.position_ned[i] - tr.position_ned[i] for i in range(2))
        lat.append(-math.sin(course) * dn + math.cos(course) * de)
        att.append(max(abs(e.euler_rad[i] - tr.euler_rad[i]) for i in range(2)))

    def rms(xs: list[float]) -> float:
        return math.sqrt(sum(x * x for x in xs) / len(xs))

    # Paper section 5: altitude 0.4-1.8 m, airspeed 0.5-1.2 m/s, lateral 2.1-3.5 m,
    # attitude 0.5-2 deg. The lower bounds catch sensors that became unrealistically perfect.
    assert 0.2 < rms(alt) < 1.8
    assert 0.3 < rms(spd) < 1.2
    assert 0.5 < rms(lat) < 3.5
    assert 0.1 < math.degrees(rms(att)) < 2.0
