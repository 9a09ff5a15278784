"""Campaign: seeds, draws, the results file (resume, torn lines), worker-count determinism, the
Wilson table and the command line. Campaign runs here are short (40 s of flight) so that CI
stays fast, but for two single runs flown to the end (one landing, one crash: about a second
each); the full campaign is a documented command (docs/campaigns.md)."""

from __future__ import annotations

import dataclasses
import io
import json
import pathlib
from typing import Any

import pytest

from crosswind.service.cli import main
from crosswind.sim.campaign import (
    CampaignError,
    CampaignSpec,
    ProgressBar,
    RunTask,
    build_scenario,
    read_results,
    run_campaign,
    run_one,
    run_seed,
)
from crosswind.sim.campaign_options import parse_crosswinds, parse_parameters, parse_plant
from crosswind.sim.campaign_summary import (
    csv_table,
    markdown_table,
    plot_rates,
    summarise,
    wilson,
)

SHORT_S = 40.0


def _spec(runs: int = 2, seed: int = 5) -> CampaignSpec:
    return CampaignSpec(modes=("straight", "ll"), crosswinds_mps=(3.0,), runs=runs, seed=seed,
                        duration_s=SHORT_S)


def _without_wall(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


# --- Wilson ------------------------------------------------------------------------------------


def test_wilson_no_successes_in_ten_gives_upper_bound_z2_over_n_plus_z2() -> None:
    lo, hi = wilson(0, 10)
    assert lo == 0.0
    assert hi == pytest.approx(1.96**2 / (10 + 1.96**2), abs=1e-3)  # 0.2775


def test_wilson_all_successes_mirrors_none() -> None:
    lo, hi = wilson(10, 10)
    assert hi == 1.0  # exactly: the interval contains the observed proportion
    assert lo == pytest.approx(1.0 - 1.96**2 / (10 + 1.96**2), abs=1e-3)


def test_wilson_half_of_ten_is_symmetric_about_one_half() -> None:
    lo, hi = wilson(5, 10)
    # centre 0.5; half-width 1.96 / 1.38415 * sqrt(0.025 + 0.0096) = 0.2634
    assert (lo, hi) == pytest.approx((0.2366, 0.7634), abs=1e-3)


def test_rate_plot_draws_cells_at_zero_and_all_successes(
        tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import crosswind.sim.campaign_summary as summary

    figures: list[Any] = []
    real_savefig = summary.atomic_savefig

    def keep_figure(fig: Any, path: pathlib.Path, **kwargs: Any) -> pathlib.Path:
        figures.append(fig)
        return real_savefig(fig, path, **kwargs)

    monkeypatch.setattr(summary, "atomic_savefig", keep_figure)
    recs = [_record("ll", "land", 0, False, 1.0), _record("straight", "go_around", 1, False, 9)]
    path = plot_rates(summarise(recs), tmp_path / "rates.png")  # 1 of 1 and 0 of 1
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (fig,) = figures
    lo_1, _ = wilson(1, 1)  # 0.2065: the bar below an all-success point
    _, hi_0 = wilson(0, 1)  # 0.7935: the bar above a no-success point
    window, go_around = fig.axes[0], fig.axes[1]
    assert (window.get_title(), go_around.get_title()) == ("window met at G", "go-around")
    for ax, ll_rate in ((window, 1.0), (go_around, 0.0)):
        bars = {c.get_label(): c for c in ax.containers}
        assert set(bars) == {"ll", "straight"}
        for mode, rate in (("ll", ll_rate), ("straight", 1.0 - ll_rate)):
            line, _, (vertical,) = bars[mode].lines
            assert list(line.get_ydata()) == [rate]
            (segment,) = vertical.get_segments()  # [[x, low], [x, high]]
            wanted = (lo_1, 1.0) if rate == 1.0 else (0.0, hi_0)
            assert tuple(segment[:, 1]) == pytest.approx(wanted, abs=1e-9), (ax.get_title(), mode)


def test_wilson_refuses_impossible_counts() -> None:
    with pytest.raises(ValueError, match="successes: 11"):
        wilson(11, 10)
    with pytest.raises(ValueError, match="n: 0"):
        wilson(0, 0)


# --- seeds, options, draws ---------------------------------------------------------------------


def test_run_seed_depends_on_master_condition_and_index_only() -> None:
    assert run_seed(1, "x3", 0) == run_seed(1, "x3", 0)
    seeds = {run_seed(m, c, i) for m in (0, 1) for c in ("x3", "x4") for i in range(20)}
    assert len(seeds) == 80  # no two runs share a seed
    # A hash, not an offset: master 1 run 0 is not master 0 run 1.
    assert run_seed(1, "x3", 0) != run_seed(0, "x3", 1)


def test_modes_of_one_condition_fly_the_same_draws() -> None:
    tasks = _spec().tasks()
    by_index: dict[int, set[int]] = {}
    for t in tasks:
        by_index.setdefault(t.index, set()).add(t.seed)
    assert all(len(s) == 1 for s in by_index.values())
    assert len(tasks) == 2 * 2


def test_parse_crosswinds_range_includes_the_stop() -> None:
    assert parse_crosswinds("0:6:1") == (0, 1, 2, 3, 4, 5, 6)
    assert parse_crosswinds("0:1:0.5") == (0.0, 0.5, 1.0)
    assert parse_crosswinds("5.5") == (5.5,)
    assert parse_crosswinds("0,3,5.5") == (0.0, 3.0, 5.5)


@pytest.mark.parametrize("text", ["a", "0:6", "0:6:0", "6:0:1"])
def test_parse_crosswinds_names_the_option_on_bad_input(text: str) -> None:
    with pytest.raises(CampaignError, match="--crosswind"):
        parse_crosswinds(text)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"modes": ("spiral",)}, "--modes: 'spiral'"),
    ({"runs": 0}, "--runs: 0"),
    ({"crosswinds_mps": (20.0,)}, "--crosswind: 20.0"),
    ({"duration_s": 1.0}, "--duration: 1.0"),
])
def test_spec_errors_name_option_and_value(kwargs: dict[str, Any], message: str) -> None:
    base = {"modes": ("ll",), "crosswinds_mps": (3.0,), "runs": 1}
    with pytest.raises(CampaignError, match=message):
        CampaignSpec(**{**base, **kwargs})


def test_draws_stay_within_their_spreads_and_reach_the_scenario() -> None:
    for i in range(30):
        t = RunTask(str(_spec().scenario_path), "ll", 4.0, i, run_seed(0, "x4", i), False, None)
        s, d = build_scenario(t)
        assert abs(d.wind_from_deg - 270.0) <= 20.0
        assert abs(d.north_m) <= 20.0 and abs(d.east_m) <= 20.0
        assert abs(d.course_deg) <= 15.0
        assert s.wind.direction_from_deg == d.wind_from_deg
        assert s.wind.speed_mps == 4.0 and s.wind.turbulence_w20_mps == 4.0
        assert (s.initial.north_m, s.initial.east_m) == (d.north_m, d.east_m)
        assert s.seed == t.seed and s.mode.value == "ll" and s.duration_s == 210.0


def test_calm_air_has_no_turbulence_and_field_keeps_its_site() -> None:
    calm, _ = build_scenario(RunTask(str(_spec().scenario_path), "ll", 0.0, 0, 1, False, None))
    assert calm.wind.turbulence_w20_mps is None
    spec = CampaignSpec(modes=("ll",), crosswinds_mps=(5.5,), runs=1, field=True)
    field, _ = build_scenario(spec.tasks()[0])
    assert field.site.alt_amsl_m == 3840.0
    assert field.site.airspeed_scale == pytest.approx(15.0 / 13.0, rel=1e-5)
    assert field.duration_s == 400.0  # the field scenario's own: room for a second attempt


# --- running, resuming, determinism -------------------------------------------------------------


def test_short_campaign_writes_one_record_per_run_and_the_manifest(tmp_path: pathlib.Path) -> None:
    records = run_campaign(_spec(), tmp_path, quiet=True)
    assert [r["key"] for r in records] == ["x3/ll/0", "x3/ll/1", "x3/straight/0",
                                           "x3/straight/1"]
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert len(lines) == 4 and all(json.loads(x)["duration_s"] == SHORT_S for x in lines)
    assert json.loads((tmp_path / "campaign.json").read_text())["seed"] == 5
    r = records[0]
    # 40 s is before G: no window yet, no go-around; airborne the whole time.
    assert r["decision"] == "not_reached" and r["window"] is None and r["go_arounds"] == 0
    assert r["windows"] == 0 and r["window_times_s"] == r["window_passed"] == []
    assert r["airborne_s"] == pytest.approx(SHORT_S, abs=0.1)
    assert set(r["draws"]) == {"wind_from_deg", "turbulence_w20_mps", "north_m", "east_m",
                               "course_deg"}


def test_same_seed_gives_same_records_with_one_or_two_workers(tmp_path: pathlib.Path) -> None:
    one = run_campaign(_spec(), tmp_path / "one", workers=1, quiet=True)
    two = run_campaign(_spec(), tmp_path / "two", workers=2, quiet=True)
    assert _without_wall(one) == _without_wall(two)
    other = run_campaign(_spec(seed=6), tmp_path / "other", quiet=True)
    assert _without_wall(other) != _without_wall(one)


def test_resume_flies_only_the_missing_runs(tmp_path: pathlib.Path) -> None:
    first = run_campaign(_spec(runs=1), tmp_path, quiet=True)
    more = run_campaign(_spec(runs=2), tmp_path, resume=True, quiet=True)
    assert len(more) == 4
    # The first part's records are kept as written (their wall times too): not flown again.
    kept = {r["key"]: r for r in more}
    assert all(kept[r["key"]] == r for r in first)
    assert len((tmp_path / "results.jsonl").read_text().splitlines()) == 4


def test_resume_drops_a_torn_last_line_and_reflies_that_run(tmp_path: pathlib.Path) -> None:
    run_campaign(_spec(runs=1), tmp_path, quiet=True)
    path = tmp_path / "results.jsonl"
    lines = path.read_text().splitlines()
    path.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # killed mid-write
    assert len(read_results(path)) == 1
    again = run_campaign(_spec(runs=1), tmp_path, resume=True, quiet=True)
    assert len(again) == 2
    assert [json.loads(x)["key"] for x in path.read_text().splitlines()] == [
        json.loads(lines[0])["key"], json.loads(lines[1])["key"]]


def test_existing_results_need_resume_and_the_same_seed(tmp_path: pathlib.Path) -> None:
    run_campaign(_spec(runs=1), tmp_path, quiet=True)
    with pytest.raises(CampaignError, match="--resume"):
        run_campaign(_spec(runs=1), tmp_path, quiet=True)
    with pytest.raises(CampaignError, match="seed 6 differs"):
        run_campaign(_spec(runs=1, seed=6), tmp_path, resume=True, quiet=True)


def test_a_corrupt_line_before_the_end_is_an_error_naming_the_line(tmp_path: pathlib.Path) -> None:
    (tmp_path / "results.jsonl").write_text('{"key": "a"}\nnot json\n{"key": "b"}\n')
    with pytest.raises(CampaignError, match="line 2"):
        read_results(tmp_path / "results.jsonl")


# --- progress, table, command line -------------------------------------------------------------


def test_progress_bar_reports_done_rate_and_eta() -> None:
    now = [0.0]
    out = io.StringIO()
    bar = ProgressBar(10, 2, stream=out, clock=lambda: now[0], every_s=0.0)
    now[0] = 60.0
    bar.update(5)  # 3 new runs in a minute: 3 runs/min, 5 left -> 100 s
    assert "5/10 runs, 3.0 runs/min, ETA 00:01:40" in out.getvalue()


def _record(mode: str, decision: str, go_arounds: int, crashed: bool,
            lateral: float) -> dict[str, Any]:
    window = None if decision == "not_reached" else {
        "truth": {"lateral_m": lateral, "height_m": 1.0, "airspeed_mps": 0.5}}
    return {"mode": mode, "crosswind_mps": 3.0, "field": False, "decision": decision,
            "window": window, "go_arounds": go_arounds, "crashed": crashed,
            "saturated_s": 10.0, "airborne_s": 100.0, "wall_s": 1.0}


def test_summary_counts_first_window_go_arounds_and_crashes() -> None:
    recs = [_record("ll", "land", 0, False, -2.0), _record("ll", "land", 0, False, 4.0),
            _record("ll", "go_around", 1, False, 30.0), _record("ll", "not_reached", 0, True, 0)]
    (cell,) = summarise(recs)
    assert (cell.passed.count, cell.go_around.count, cell.crash.count, cell.runs) == (2, 1, 1, 4)
    assert cell.median_abs_lateral_m == 4.0  # |-2|, |4|, |30|: the run without G is left out
    assert cell.early.count == 0  # records without "early" (from before it was counted)
    recs[3]["early"], recs[3]["go_arounds"] = 1, 1  # went around on the forecast, never at G
    (cell,) = summarise(recs)
    assert (cell.early.count, cell.go_around.count) == (1, 2)
    head, _, row = markdown_table([cell]).splitlines()
    col = dict(zip(head.split(" | "), row.split(" | "), strict=True))
    assert col["early go-around (forecast)"].startswith("25 % [")
    assert col["go-around"].startswith("50 % [")
    assert cell.mean_saturated_share == pytest.approx(0.1)
    lo, hi = wilson(2, 4)
    assert f"50 % [{100 * lo:.0f}, {100 * hi:.0f}]" in markdown_table([cell])


def _stop(on_runway: bool) -> dict[str, Any]:
    return {"time_s": 130.0, "along_m": 260.0, "right_m": -6.0 if on_runway else 31.0,
            "on_runway": on_runway}


def test_landed_is_a_stop_on_the_runway_without_a_crash() -> None:
    recs = [_record("ll", "land", 0, False, 1.0) for _ in range(5)]
    recs[0]["stop"] = _stop(True)  # the one good landing
    recs[1]["stop"] = _stop(False)  # rolled off the side of the runway: stopped, not landed
    recs[2]["stop"], recs[2]["crashed"] = _stop(True), True  # came to rest on it, crashed
    recs[3]["stop"] = None  # still airborne at the end
    # recs[4]: a record from before "stop" was written
    (cell,) = summarise(recs)
    assert (cell.landed.count, cell.crash.count, cell.runs) == (1, 1, 5)
    head, _, row = markdown_table([cell]).splitlines()
    col = dict(zip(head.split(" | "), row.split(" | "), strict=True))
    assert col["landed and stopped"].startswith("20 % [")
    assert col["crash"].startswith("20 % [")
    head, row = csv_table([cell]).splitlines()
    assert dict(zip(head.split(","), row.split(","), strict=True))["landed"] == "0.2000"


def _fly_one(key: str, field: bool, **parameters: float) -> dict[str, Any]:
    cond, mode, index = key.split("/")
    spec = CampaignSpec(modes=(mode,), crosswinds_mps=(float(cond.split("x")[-1]),),
                        runs=int(index) + 1, field=field, parameters=tuple(parameters.items()))
    (task,) = [t for t in spec.tasks() if t.key == key]
    return run_one(task)


@pytest.fixture(scope="module")
def landed_record() -> dict[str, Any]:
    # x0/ll/0 (calm air, the full 210 s): lands and stops on the runway, ~1 s of wall time.
    return _fly_one("x0/ll/0", field=False)


@pytest.fixture(scope="module")
def crashed_record() -> dict[str, Any]:
    # field-x5.5/helix/16 with the tuned set but no balk: a wing-tip strike in the flare
    # (test_tuned_landing.py flies the same draw).
    return _fly_one("field-x5.5/helix/16", field=True, CW_VF_KLINE=0.5, CW_WIND_SRC=1,
                    CW_FEAS_ENABLE=1, CW_ALT_LEAD=2.0, CW_BALK_ROLL=0.0)


def test_a_run_that_lands_records_touchdown_and_stop_on_the_runway(
        landed_record: dict[str, Any]) -> None:
    r = landed_record
    assert r["crashed"] is False and r["crash_reason"] is None
    assert (r["decision"], r["end_reason"], r["final_phase"]) == ("land", "stopped", "stopped")
    td, stop = r["touchdown"], r["stop"]
    assert td["on_runway"] is True and stop["on_runway"] is True
    assert 0.0 < td["along_m"] < stop["along_m"]  # rolled on along the runway after touchdown
    assert td["time_s"] < stop["time_s"] < r["duration_s"]  # stopped before the time was up
    assert r["airborne_s"] == pytest.approx(td["time_s"], abs=0.1)
    (cell,) = summarise([r])
    assert (cell.landed.count, cell.crash.count) == (1, 0)


def test_a_run_that_crashes_records_the_crash_and_is_not_landed(
        crashed_record: dict[str, Any]) -> None:
    r = crashed_record
    assert r["crashed"] is True and "wing-tip strike" in r["crash_reason"]
    assert r["end_reason"] == "crash"
    td, stop = r["touchdown"], r["stop"]
    assert td is not None and stop is not None
    assert stop["time_s"] == td["time_s"]  # the crash ends the run at ground contact
    # It came to rest on the runway, yet a crash is not "landed and stopped".
    assert stop["on_runway"] is True
    (cell,) = summarise([r])
    assert (cell.landed.count, cell.crash.count) == (0, 1)


def test_command_line_runs_a_campaign_and_writes_table_csv_plot(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    rc = main(["campaign", "--runs", "1", "--modes", "ll", "--crosswind", "2", "--duration",
               str(SHORT_S), "--out", str(out), "--quiet"])
    assert rc == 0
    assert {p.name for p in out.iterdir()} >= {"results.jsonl", "summary.md", "summary.csv",
                                               "rates.png", "campaign.json"}
    assert "| 2 | ll | 1 |" in capsys.readouterr().out
    rc = main(["campaign", "--modes", "ll,spiral", "--out", str(tmp_path / "d")])
    assert rc == 2
    assert "--modes: 'spiral'" in capsys.readouterr().err


def test_doc_section_is_replaced_in_place_and_the_rest_kept(tmp_path: pathlib.Path) -> None:
    doc = tmp_path / "docs" / "campaigns.md"
    doc.parent.mkdir()
    doc.write_text("# Landing campaigns\n\nHand-written introduction.\n")
    out = tmp_path / "camp-a"
    argv = ["campaign", "--runs", "1", "--modes", "ll", "--crosswind", "2", "--duration",
            str(SHORT_S), "--out", str(out), "--quiet", "--doc", str(doc)]
    assert main(argv) == 0
    assert main([*argv, "--resume"]) == 0  # a second pass rewrites the same section
    text = doc.read_text()
    assert text.startswith("# Landing campaigns\n\nHand-written introduction.\n")
    assert text.count("<!-- BEGIN campaign camp-a ") == 1
    assert text.count("<!-- END campaign camp-a -->") == 1
    assert f"`crosswind campaign --runs 1 --modes ll --crosswind 2 --duration 40 --seed 0 " \
           f"--workers 1 --out {out} --doc {doc}`" in text
    assert "| 2 | ll | 1 |" in text and "![camp-a](figures/camp-a.png)" in text
    assert (doc.parent / "figures" / "camp-a.png").stat().st_size > 0


def test_a_mode_without_a_pattern_at_the_field_site_is_refused_before_flying(
        tmp_path: pathlib.Path) -> None:
    # 15 m/s command airspeed + 8 m/s planning wind: R_min = 23^2 / (g tan 20 deg) = 148 m,
    # more than l_DE / 2 = 125 m, so CASE 2 (L-L) has no radius there.
    spec = CampaignSpec(modes=("helix", "ll"), crosswinds_mps=(5.5,), runs=1, field=True)
    with pytest.raises(CampaignError, match=r"--modes: 'll': cannot plan at field-x5\.5"):
        run_campaign(spec, tmp_path / "f", quiet=True)
    assert not (tmp_path / "f" / "results.jsonl").exists()


def test_set_parameters_reach_every_run_and_the_manifest(tmp_path: pathlib.Path) -> None:
    params = parse_parameters(["CW_BALK_ROLL=4", "CW_FF_ENABLE = 1"])
    assert params == (("CW_BALK_ROLL", 4.0), ("CW_FF_ENABLE", 1.0))
    spec = CampaignSpec(modes=("ll",), crosswinds_mps=(2.0,), runs=1, duration_s=SHORT_S,
                        parameters=params)
    (task,) = spec.tasks()
    scenario, _ = build_scenario(task)
    assert scenario.parameters["CW_BALK_ROLL"] == 4.0 and scenario.parameters["CW_FF_ENABLE"] == 1
    assert spec.manifest()["parameters"] == {"CW_BALK_ROLL": 4.0, "CW_FF_ENABLE": 1.0}
    # Without --set the manifest is what it was, so older campaigns still resume.
    assert "parameters" not in CampaignSpec(modes=("ll",), crosswinds_mps=(2.0,), runs=1
                                            ).manifest()


@pytest.mark.parametrize("item", ["CW_BALK_ROLL", "=4", "CW_BALK_ROLL=four", "X=nan"])
def test_a_malformed_set_names_the_option_and_the_item(item: str) -> None:
    with pytest.raises(CampaignError, match=r"--set: .*must be NAME=NUMBER"):
        parse_parameters([item])


def test_an_unknown_or_out_of_range_set_is_refused_before_flying(tmp_path: pathlib.Path) -> None:
    for item, message in (("CW_NOPE=1", "parameters.CW_NOPE: 1.0: unknown parameter"),
                          ("CW_BALK_ROLL=90", r"parameters.CW_BALK_ROLL: 90.0: must be within")):
        spec = CampaignSpec(modes=("ll",), crosswinds_mps=(2.0,), runs=1,
                            parameters=parse_parameters([item]))
        with pytest.raises(CampaignError, match=r"--set: .*" + message):
            run_campaign(spec, tmp_path / "s", quiet=True)
        assert not (tmp_path / "s" / "results.jsonl").exists()


# --- --plant: airframe and sensitivity variants --------------------------------------------------


def test_plant_overrides_reach_the_simulator_and_the_manifest() -> None:
    from crosswind.sim.runner import make_simulator, prepare_landing

    plant = parse_plant(["autopilot.params.DIFF_THR_MAX=0.4", "wind.turbulence_scale.p = 0"])
    assert plant == (("autopilot.params.DIFF_THR_MAX", 0.4), ("wind.turbulence_scale.p", 0.0))
    spec = CampaignSpec(modes=("ll",), crosswinds_mps=(2.0,), runs=1, duration_s=SHORT_S,
                        plant=plant)
    (task,) = spec.tasks()
    scenario, _ = build_scenario(task)
    sim = make_simulator(scenario, prepare_landing(scenario))
    assert sim.autopilot.params["DIFF_THR_MAX"] == 0.4
    assert sim.config.wind.turbulence_scale.p == 0.0 and sim.config.wind.turbulence_scale.v == 1
    # The scenario's own wind still decides speed and turbulence.
    assert sim.config.wind.speed_mps == 2.0 and sim.config.wind.w20_mps == 2.0
    assert spec.manifest()["plant"] == {"autopilot.params.DIFF_THR_MAX": 0.4,
                                        "wind.turbulence_scale.p": 0.0}
    assert "plant" not in CampaignSpec(modes=("ll",), crosswinds_mps=(2.0,), runs=1).manifest()


@pytest.mark.parametrize(("item", "message"), [
    ("DIFF_THR_MAX=0.4", "must be KEY=VALUE with a dotted KEY"),
    ("autopilot.params.DIFF_THR_MAX", "must be KEY=VALUE"),
    ("autopilot..DIFF_THR_MAX=1", "must be KEY=VALUE"),
    ("autopilot.params.DIFF_THR_MAX=much", "the value must be a number or true / false"),
    ("autopilot.params.DIFF_THR_MAX=inf", "the value must be finite"),
    ("wind.speed_mps=3", r"wind\.speed_mps: set by the scenario"),
    ("wind.gust_e_mps=3", r"wind\.gust_e_mps: set by the scenario \(wind\.gust\)"),
    ("initial.course_deg=3", r"initial: set by the scenario"),
])
def test_a_malformed_or_scenario_owned_plant_key_is_refused(item: str, message: str) -> None:
    with pytest.raises(CampaignError, match=r"--plant: .*" + message):
        parse_plant([item])


def test_a_plant_key_replaces_what_the_scenario_holds_there() -> None:
    from crosswind.sim.campaign import nest_plant

    base = {"wind": {"turbulence_scale": 1.0}, "autopilot": {"params": {"GUIDED_P": 4000.0}}}
    out = nest_plant((("wind.turbulence_scale.p", 0.0), ("autopilot.params.GUIDED_D", 1.0)),
                     base)
    assert out == {"wind": {"turbulence_scale": {"p": 0.0}},
                   "autopilot": {"params": {"GUIDED_P": 4000.0, "GUIDED_D": 1.0}}}
    assert base["wind"] == {"turbulence_scale": 1.0}  # not changed in place


def test_overlapping_plant_keys_are_refused() -> None:
    with pytest.raises(CampaignError, match="overlaps"):
        parse_plant(["wind.turbulence_scale=1", "wind.turbulence_scale.p=0"])


@pytest.mark.parametrize(("item", "message"), [
    ("autopilot.params.NOPE=1", "unknown autopilot parameter 'NOPE'"),
    ("autopilot.params.DIFF_THR_MAX=0.9", r"DIFF_THR_MAX must be within \[0\.0, 0\.5\]"),
    ("wind.turbulence_scale.x=0", r"turbulence_scale: unknown key\(s\) x"),
])
def test_an_unknown_or_out_of_range_plant_value_is_refused_before_flying(
        tmp_path: pathlib.Path, item: str, message: str) -> None:
    spec = CampaignSpec(modes=("ll",), crosswinds_mps=(2.0,), runs=1, plant=parse_plant([item]))
    with pytest.raises(CampaignError, match=r"--plant: .*" + message):
        run_campaign(spec, tmp_path / "p", quiet=True)
    assert not (tmp_path / "p" / "results.jsonl").exists()


def test_a_campaign_with_set_or_plant_does_not_resume_without_them(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "c"
    with_both = CampaignSpec(modes=("ll",), crosswinds_mps=(0.0,), runs=1, duration_s=SHORT_S,
                             parameters=(("CW_BALK_ROLL", 4.0),),
                             plant=(("wind.turbulence_scale.p", 0.0),))
    run_campaign(with_both, out, quiet=True)
    for spec, name in ((dataclasses.replace(with_both, plant=()), "plant"),
                       (dataclasses.replace(with_both, parameters=()), "parameters")):
        with pytest.raises(CampaignError, match=rf"--resume: {name} {{}} differs"):
            run_campaign(dataclasses.replace(spec, runs=2), out, resume=True, quiet=True)
    assert len(read_results(out / "results.jsonl")) == 1
