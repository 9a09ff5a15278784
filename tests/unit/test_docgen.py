"""Generated references: the committed docs match the code, and what they state is what the
schema and the configuration reader enforce."""

from __future__ import annotations

import difflib
import pathlib
import re
from typing import Any

import pytest
import yaml

from crosswind.service import docgen
from crosswind.service.config import ConfigError, load_config

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "crosswind.yaml"
YAML_FIELDS = {
    "altitude_frame", "state_dir", "landing.pattern", "landing.aircraft", "landing.source",
    "landing.waypoints", "logging.level", "logging.tlog", "logging.decisions",
    "logging.min_free_mb", "mavlink.connection", "mavlink.system_id",
    "mavlink.autopilot_system_id", "mavlink.component_id", "mavlink.heartbeat_timeout_s",
    "mavlink.telemetry_rate_hz", "mavlink.signing_key_file", "mavlink.signing_passphrase",
    "mavlink.require_signed", "policies.engage", "policies.final_phase", "policies.hand_back",
    "policies.on_startup_in_guided", "policies.telemetry_timeout_s", "policies.max_refusals",
}


@pytest.mark.parametrize("name", [docgen.PARAMETERS_FILE, docgen.CONFIGURATION_FILE])
def test_committed_reference_matches_the_code(name: str, tmp_path: pathlib.Path) -> None:
    docgen.write_docs(tmp_path, CONFIG)
    fresh = (tmp_path / name).read_text()
    committed_path = ROOT / "docs" / name
    committed = committed_path.read_text() if committed_path.exists() else ""
    diff = "".join(difflib.unified_diff(committed.splitlines(True), fresh.splitlines(True),
                                        f"docs/{name} (committed)", "generated", n=1))
    assert fresh == committed, (f"docs/{name} is out of date with the code; regenerate with "
                                f"`{docgen.REGENERATE}` and commit it:\n{diff}")


def _rows(markdown: str) -> dict[str, list[str]]:
    out = {}
    for line in markdown.splitlines():
        m = re.match(r"\| `([^`]+)` \|(.*)\|$", line)
        if m:
            out[m.group(1)] = [c.strip() for c in m.group(2).split(" | ")]
    return out


def test_parameter_reference_has_every_parameter_with_default_range_unit_and_effect() -> None:
    specs = docgen.load_specs(CONFIG)
    rows = _rows(docgen.parameters_markdown(CONFIG))
    assert list(rows) == [s.name for s in specs]  # schema order, nothing extra
    # Hand-derived from paper_table6.yaml (window 6 m), aircraft.yaml (20 deg) and the schema.
    assert rows["CW_WIN_LAT"] == ["6", "0.5 .. 50", "m", "next pattern",
                                  "window at G: lateral bias"]
    assert rows["CW_BANK_MAX"][:4] == ["20", "5 .. 45", "deg", "next pattern"]
    assert rows["CW_VF_KLINE"][:3] == ["0.1", "0.001 .. 2", "1/s"]
    assert rows["CW_TLM_TIMEOUT"][:4] == ["2", "0.2 .. 30", "s", "immediately"]
    assert rows["CW_ENABLE"][2:4] == ["-", "immediately"]
    for s in specs:
        assert rows[s.name][4], f"{s.name}: empty description"


def test_parameter_defaults_follow_the_configuration_files(tmp_path: pathlib.Path) -> None:
    pattern = yaml.safe_load((ROOT / "config" / "landing" / "paper_table6.yaml").read_text())
    pattern["window"]["lateral_m"] = 9.0
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(pattern))
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({
        "landing": {"pattern": "p.yaml", "aircraft": str(ROOT / "config" / "aircraft.yaml")},
        "policies": {"final_phase": "autopilot"}}))
    rows = _rows(docgen.parameters_markdown(tmp_path / "c.yaml"))
    assert (rows["CW_WIN_LAT"][0], rows["CW_FINAL_POL"][0]) == ("9", "1")


def test_configuration_reference_lists_every_field_the_reader_accepts() -> None:
    fields = {f.path: f for f in docgen.config_fields()}
    assert set(fields) == YAML_FIELDS
    hb = fields["mavlink.heartbeat_timeout_s"]
    assert (hb.default, hb.allowed) == ("`3`", "number, 0.5 to 60")
    assert (fields["mavlink.system_id"].default, fields["mavlink.system_id"].allowed) == (
        "`0`", "integer, 0 to 255")
    assert fields["landing.pattern"].default == "required"
    assert fields["state_dir"].default == "`/var/lib/crosswind`"
    assert fields["mavlink.connection"].default == "`udpin:127.0.0.1:14551`"
    assert fields["altitude_frame"].allowed == "relative or amsl"
    assert fields["mavlink.require_signed"].rules == [
        "needs signing_key_file or signing_passphrase"]
    engage = fields["policies.engage"].allowed
    assert engage.startswith("`on_guided`: start the landing when the pilot selects GUIDED; ")
    assert "`request_guided`: crosswind requests GUIDED itself" in engage


def _config(tmp_path: pathlib.Path, path: str, value: Any) -> pathlib.Path:
    data: dict[str, Any] = {"landing": {"pattern": str(ROOT / "config" / "landing" /
                                                       "paper_table6.yaml"),
                                        "aircraft": str(ROOT / "config" / "aircraft.yaml")}}
    head, _, key = path.rpartition(".")
    (data.setdefault(head, {}) if head else data)[key] = value
    out = tmp_path / "c.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def _problems(cfg: pathlib.Path) -> list[str]:
    try:
        load_config(cfg)
    except ConfigError as exc:
        return exc.problems
    return []


def test_documented_ranges_and_choices_are_the_ones_the_reader_enforces(
        tmp_path: pathlib.Path) -> None:
    checked = 0
    for f in docgen.config_fields():
        m = re.fullmatch(r"(number|integer), (\S+) to (\S+)", f.allowed)
        if m:
            lo, hi = float(m.group(2)), float(m.group(3))
            cast = int if m.group(1) == "integer" else float
            for inside in (lo, hi):
                assert _problems(_config(tmp_path, f.path, cast(inside))) == [], f.path
            for outside in (lo - 1, hi + 1):
                problems = _problems(_config(tmp_path, f.path, cast(outside)))
                assert len(problems) == 1 and f": {f.path}: " in problems[0], (f.path, problems)
            checked += 1
        for choice in re.findall(r"`([a-z_]+)`(?::|;|$)", f.allowed):
            if f.allowed.startswith("`true`"):
                continue
            cfg = _config(tmp_path, f.path, choice)
            if (f.path, choice) == ("landing.source", "wpl"):  # wpl needs its file, rightly
                text = cfg.read_text().replace("source: wpl", "source: wpl\n  waypoints: " + str(
                    ROOT / "config" / "landing" / "paper_table6.waypoints"))
                cfg.write_text(text)
            assert _problems(cfg) == [], (f.path, choice)
            checked += 1
    # 4 number + 4 integer fields; 2 + 2 + 3 + 2 + 3 (landing.source) enum choices
    assert checked == 8 + 12


def test_a_field_without_a_description_fails_generation(monkeypatch: pytest.MonkeyPatch) -> None:
    fields = dict(docgen.CONFIG_FIELDS)
    del fields["mavlink.telemetry_rate_hz"]
    monkeypatch.setattr(docgen, "CONFIG_FIELDS", fields)
    with pytest.raises(docgen.DocgenError, match=r"'mavlink\.telemetry_rate_hz' has no "
                                                 "description"):
        docgen.configuration_markdown()


def test_a_description_of_a_removed_field_fails_generation(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(docgen, "CONFIG_FIELDS", {**docgen.CONFIG_FIELDS, "mavlink.baud": "x"})
    with pytest.raises(docgen.DocgenError, match=r"mavlink\.baud.*no longer reads"):
        docgen.config_fields()
