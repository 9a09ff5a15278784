"""The tuned beyond-the-paper set on single campaign draws (in process, the plant and the
guidance library; issue #7). Each test names the draw (docs/campaigns.md: crosswind / mode /
index, seeded from the campaign's master seed 0) and flies it with and without one switch."""

from __future__ import annotations

from dataclasses import replace

import pytest

from crosswind.guidance.landing.machine import EventKind
from crosswind.sim.campaign import CampaignSpec, build_scenario
from crosswind.sim.report import build_report
from crosswind.sim.runner import Flight, run_scenario
from crosswind.sim.scenario import Scenario

TUNED = {"CW_VF_KLINE": 0.5, "CW_WIND_SRC": 1, "CW_FEAS_ENABLE": 1, "CW_ALT_LEAD": 2.0,
         "CW_BALK_ROLL": 4.0}


def _draw(key: str, duration_s: float = 200.0) -> Scenario:
    cond, mode, index = key.split("/")
    field = cond.startswith("field")
    spec = CampaignSpec(modes=(mode,), crosswinds_mps=(float(cond.split("x")[-1]),),
                        runs=int(index) + 1, field=field,
                        duration_s=None if field else duration_s)
    (task,) = [t for t in spec.tasks() if t.key == key]
    return build_scenario(task)[0]


def _fly(s: Scenario, **parameters: float) -> Flight:
    return run_scenario(replace(s, parameters={**s.parameters, **parameters}))


@pytest.mark.parametrize("key", ["x5/ll/9", "x5/ll/49"])
def test_the_line_gain_takes_the_offset_at_g_out_in_gusty_crosswind(key: str) -> None:
    # The paper's kbar 0.1 on lines turns a 5 m offset into ~1 deg of course correction, less
    # than the slow course loop's own error in 5 m/s of gusty crosswind: these draws reach G
    # 14 m upwind of the final. kbar 0.5 pulls them in.
    s = _draw(key)
    paper = build_report(_fly(s)).windows[0]
    tuned = build_report(_fly(s, CW_VF_KLINE=0.5)).windows[0]
    assert not paper.passed and abs(paper.estimate.lateral_m) > 12.0
    assert tuned.passed and abs(tuned.estimate.lateral_m) < 3.0


def test_the_altitude_lead_takes_the_height_lag_at_g_out_in_calm_air() -> None:
    s = _draw("x0/ll/0")
    lagging = build_report(_fly(s, CW_VF_KLINE=0.5)).windows[0]
    led = build_report(_fly(s, CW_VF_KLINE=0.5, CW_ALT_LEAD=2.0)).windows[0]
    assert lagging.estimate.height_m > 1.5
    assert abs(led.estimate.height_m) < 0.5 * lagging.estimate.height_m


def test_field_condition_a_wing_going_down_high_in_the_flare_goes_around_not_into_the_ground(
        ) -> None:
    # field-x5.5/helix/16: the flare starts (at I) ~6 m up and a gust rolls the wing past 20
    # deg within 1.5 s; without the balk it strikes a tip. The tuned set balks at once and the
    # aircraft climbs away.
    s = _draw("field-x5.5/helix/16")
    unbalked = {**TUNED, "CW_BALK_ROLL": 0.0}
    crashed = _fly(s, **unbalked)
    assert crashed.crash_reason is not None and "wing-tip strike" in crashed.crash_reason
    flown = _fly(s, **TUNED)
    assert flown.crash_reason is None
    balks = [e for e in flown.events if e.kind is EventKind.BALKED_LANDING]
    assert balks
    after = flown.series["t"] > balks[0].time_s + 20.0
    assert flown.series["truth_h"][after].min() > 10.0


def test_a_final_no_steeper_than_4_deg_arrives_at_g_at_the_approach_speed() -> None:
    # x7/ll/24: on the paper's 6.6-7.6 deg final the idle glide cannot hold 11 m/s and the
    # tuned set reaches G 4.4 m/s fast (airspeed miss; lateral and height in the window).
    # With F, E and D moved back to a 4 deg final it arrives within 1.5 m/s and passes.
    s = _draw("x7/ll/24", duration_s=230.0)
    steep = build_report(_fly(s, **TUNED)).windows[0]
    shallow = build_report(_fly(s, **TUNED, CW_GLIDE_MAX=4.0)).windows[0]
    assert not steep.passed and steep.estimate.airspeed_mps > 3.0
    assert shallow.passed and abs(shallow.estimate.airspeed_mps) < 1.5


def test_in_8_ms_of_crosswind_a_crab_limit_keeps_the_slower_final_on_its_track() -> None:
    # x8/ll/12 on the 4 deg final at the planned 11-12 m/s: a 47 deg crab, little along-track
    # ground speed, and a gust swings the course over ground until the course loop turns the
    # aircraft into the wind and off the final (hundreds of metres from G). CW_CRAB_MAX 40
    # plans E, F, G at 8 / sin 40 = 12.4 m/s and the draw meets the window.
    s = _draw("x8/ll/12", duration_s=300.0)
    glide = {**TUNED, "CW_GLIDE_MAX": 4.0}
    blown = build_report(_fly(s, **glide)).windows[0]
    held = build_report(_fly(s, **glide, CW_CRAB_MAX=40.0)).windows[0]
    assert abs(blown.estimate.lateral_m) > 50.0
    assert held.passed and abs(held.estimate.lateral_m) < 6.0


def test_a_rangefinder_flares_the_landing_the_drifted_height_estimate_flew_into_the_ground(
        ) -> None:
    # x1/straight/16 (third-round tuned set, as in its campaign): the height estimate reads
    # ~1.5 m high at the runway, the aircraft meets the ground on the glide before the flare
    # (1.2 m/s of sink at 10.9 m/s) and pitches past -5 deg. With the rangefinder correction
    # from G the same draw flares and stops on the runway.
    s = _draw("x1/straight/16", duration_s=210.0)
    tuned = {**TUNED, "CW_UNSTAB_ROLL": 15.0}
    crashed = _fly(s, **tuned)
    assert crashed.crash_reason is not None and "pitch" in crashed.crash_reason
    hit = build_report(crashed).touchdown
    flown = _fly(s, **tuned, CW_RNG_LAND=1.0)
    assert flown.crash_reason is None
    td = build_report(flown).touchdown
    assert hit is not None and td is not None and td.on_runway
    # Flared: it floats on (18 m further here) and meets the runway sinking slower.
    assert td.along_m > hit.along_m + 10.0 and td.sink_mps < hit.sink_mps - 0.1
    assert flown.events[-1].kind is EventKind.STOPPED


FIFTH_ROUND = {**TUNED, "CW_UNSTAB_ROLL": 15.0, "CW_GLIDE_MAX": 4.0, "CW_GLIDE_XW": 4.5,
               "CW_CRAB_MAX": 40.0, "CW_RNG_LAND": 1.0}
"""The fifth round's tuned set (docs/campaigns.md), as flown where its ten crashes were found."""


def test_a_fast_touchdown_in_gusts_rolls_out_on_the_pitch_hold_not_onto_the_nose_wheel(
        ) -> None:
    # x2/helix/26 touches down at 8.6 m/s, the wing still lifting; with a neutral elevator on
    # the ground (the plant until the seventh round) it pitched past -5 deg on the roll-out.
    # The autopilot now holds LAND_PITCH_DEG until stopped, as ArduPlane's flare does.
    flown = _fly(_draw("x2/helix/26", duration_s=240.0), **FIFTH_ROUND)
    td = build_report(flown).touchdown
    assert flown.crash_reason is None
    assert td is not None and td.on_runway and td.airspeed_mps > 8.0
    assert flown.events[-1].kind is EventKind.STOPPED


EIGHTH_ROUND = {**FIFTH_ROUND, "CW_BALK_SLOPE": 0.5, "CW_BALK_SLP_XW": 1.5}
"""The eighth round's tuned set: the balk limit grows with the height, in light wind only."""


def test_in_light_gusty_wind_the_balk_slope_lands_what_the_flat_limit_goes_around() -> None:
    # x1/ll/5: 1 m/s across with W20 1 m/s; a gust rolls the wing past 4 deg high in the flare,
    # which the flat limit balks. With 0.5 deg/m (planned in light wind: CW_BALK_SLP_XW 1.5)
    # the same roll is within the limit, the wings come level and it lands. With the
    # threshold below the wind (0.5 m/s) the flat limit is flown and it balks as before.
    s = _draw("x1/ll/5", duration_s=150.0)
    sloped = _fly(s, **EIGHTH_ROUND)
    td = build_report(sloped).touchdown
    assert sloped.crash_reason is None
    assert not [e for e in sloped.events if e.kind is EventKind.BALKED_LANDING]
    assert td is not None and td.on_runway
    assert sloped.events[-1].kind is EventKind.STOPPED
    flat = _fly(s, **{**EIGHTH_ROUND, "CW_BALK_SLP_XW": 0.5})
    (balk,) = [e for e in flat.events if e.kind is EventKind.BALKED_LANDING]
    assert "beyond 4.0 deg" in balk.reason


def _back_on_the_pattern(f: Flight) -> tuple[float, float | None]:
    """(time the first go-around starts, time the aircraft is back on A-B or None)."""
    t = f.series["t"]
    first = next(i for i, n in enumerate(f.leg) if n.startswith("go-around"))
    back = next((float(t[i]) for i in range(first, len(t)) if f.leg[i] == "A-B"), None)
    return float(t[first]), back


def test_in_strong_wind_the_go_around_in_the_air_mass_is_back_on_the_pattern_sooner() -> None:
    # x7/helix/0 misses the window at G (262 s, lateral). Over the ground the way back to A
    # is drawn with arcs for 13 + 8 m/s and is still flying its last one 100 s later; in the
    # air mass (constant-bank arcs at the airspeed) it is back on A-B in under a minute.
    s = _draw("x7/helix/0", duration_s=360.0)
    ground, air = _fly(s, **EIGHTH_ROUND), _fly(s, **EIGHTH_ROUND, CW_TROCHOID=1)
    g_start, g_back = _back_on_the_pattern(ground)
    a_start, a_back = _back_on_the_pattern(air)
    assert g_start == pytest.approx(a_start) == pytest.approx(262.0, abs=1.0)
    assert g_back is None
    assert a_back is not None and a_back - a_start < 60.0
    assert ground.crash_reason is None and air.crash_reason is None
