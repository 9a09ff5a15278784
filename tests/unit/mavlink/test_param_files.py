"""Parameter persistence (atomic, corruption kept aside) and the .param / .params formats."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from crosswind.mavlink.param_files import (
    ParamFileError,
    format_mp_param,
    format_qgc_params,
    parse_mp_param,
    parse_qgc_params,
)
from crosswind.mavlink.params import ParamStore, float32

VALUES = {"CW_KPATH_LINE": float32(0.1), "CW_WIN_LAT": 6.0, "CW_CHI_INF": float32(0.5236)}


def test_store_round_trip(tmp_path: Path) -> None:
    store = ParamStore(tmp_path / "sub" / "params.json")  # the directory is created
    store.save(VALUES)
    assert ParamStore(store.path).load() == VALUES


def test_missing_file_means_defaults_without_error(tmp_path: Path) -> None:
    store = ParamStore(tmp_path / "params.json")
    assert store.load() == {}
    assert store.last_error is None


class Killed(BaseException):
    """Stands in for the process dying between the write and the rename."""


def test_crash_between_write_and_rename_leaves_the_old_file_intact(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store = ParamStore(tmp_path / "params.json")
    store.save({"CW_WIN_LAT": 6.0})
    before = store.path.read_bytes()

    def die(src: str, dst: str) -> None:
        # The new content is complete and synced in the temp file at this point.
        assert json.loads(Path(src).read_text())["values"] == {"CW_WIN_LAT": 9.0}
        raise Killed

    monkeypatch.setattr(os, "replace", die)
    with pytest.raises(Killed):
        store.save({"CW_WIN_LAT": 9.0})
    monkeypatch.undo()
    assert store.path.read_bytes() == before
    assert ParamStore(store.path).load() == {"CW_WIN_LAT": 6.0}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.json"]  # temp removed


def test_temp_file_left_by_a_sigkill_does_not_affect_loading(tmp_path: Path) -> None:
    store = ParamStore(tmp_path / "params.json")
    store.save({"CW_WIN_LAT": 7.0})
    (tmp_path / ".params.json.abc123.tmp").write_text('{"format": "crosswind-params", "val')
    assert ParamStore(store.path).load() == {"CW_WIN_LAT": 7.0}


def test_save_fsyncs_the_file_and_the_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    synced: list[str] = []
    real_fsync = os.fsync

    def spy(fd: int) -> None:
        synced.append("dir" if os.path.isdir(f"/proc/self/fd/{fd}") else "file")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", spy)
    ParamStore(tmp_path / "params.json").save(VALUES)
    assert synced == ["file", "dir"]


@pytest.mark.parametrize(
    ("content", "cause"),
    [
        ("{not json", "Expecting property name"),
        ('{"format": "other", "values": {}}', "'format' is not 'crosswind-params'"),
        ('{"format": "crosswind-params", "values": {"A": "x"}}', "value of 'A' is 'x'"),
    ],
)
def test_corrupted_file_is_kept_aside_and_reported(
    tmp_path: Path, content: str, cause: str
) -> None:
    path = tmp_path / "params.json"
    path.write_text(content)
    store = ParamStore(path)
    assert store.load() == {}
    aside = tmp_path / "params.json.corrupt-0"
    assert aside.read_text() == content
    assert store.last_error is not None
    assert str(path) in store.last_error and cause in store.last_error
    assert f"kept as {aside.name}" in store.last_error
    # A second corruption does not overwrite the first one kept aside.
    path.write_text("garbage 2")
    store.load()
    assert aside.read_text() == content
    assert (tmp_path / "params.json.corrupt-1").read_text() == "garbage 2"


# -- Mission Planner .param -----------------------------------------------------------------


def test_mp_param_round_trip_uses_shortest_float32_text() -> None:
    text = format_mp_param(VALUES)
    assert text == "CW_CHI_INF,0.5236\nCW_KPATH_LINE,0.1\nCW_WIN_LAT,6\n"
    assert {k: float32(v) for k, v in parse_mp_param(text).items()} == VALUES


def test_mp_param_reader_skips_comments_and_accepts_whitespace_separator() -> None:
    text = "# saved by Mission Planner\n\nCW_WIN_LAT,7.5  # metres\nCW_KPATH_LINE\t0.2\n"
    assert parse_mp_param(text) == {"CW_WIN_LAT": 7.5, "CW_KPATH_LINE": 0.2}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("CW_A,1\nCW_B,abc\n", "my.param:2: value 'abc': not a number"),
        ("CW_A,1,2\n", "my.param:1: line 'CW_A,1,2': expected NAME,VALUE"),
        ("CW_A,nan\n", "my.param:1: value 'nan': not finite"),
        ("CW_SEVENTEEN_CHAR,1\n", "my.param:1: name 'CW_SEVENTEEN_CHAR': must be 1-16"),
    ],
)
def test_mp_param_errors_name_line_field_and_value(text: str, message: str) -> None:
    with pytest.raises(ParamFileError) as info:
        parse_mp_param(text, "my.param")
    assert str(info.value).startswith(message)


# -- QGroundControl .params -----------------------------------------------------------------


def test_qgc_params_round_trip_with_ids_and_real32_type() -> None:
    text = format_qgc_params(VALUES, system_id=1, component_id=191)
    rows = [line for line in text.splitlines() if not line.startswith("#")]
    assert rows[0] == "1\t191\tCW_CHI_INF\t0.5236\t9"
    assert len(rows) == 3
    assert {k: float32(v) for k, v in parse_qgc_params(text).items()} == VALUES


def test_qgc_params_filter_by_component() -> None:
    text = "1\t1\tTECS_CLMB_MAX\t5\t9\n1\t191\tCW_WIN_LAT\t6\t9\n"
    assert parse_qgc_params(text, component_id=191) == {"CW_WIN_LAT": 6.0}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1\t191\tCW_A\t1\n", "q.params:1: line '1\\t191\\tCW_A\\t1': expected 5 tab-separated"),
        ("x\t191\tCW_A\t1\t9\n", "q.params:1: sysid 'x': not an integer"),
        ("#c\n1\t191\tCW_A\tone\t9\n", "q.params:2: value 'one': not a number"),
        ("1\t191\tCW_A\t1\tREAL\n", "q.params:1: type 'REAL': not an integer"),
    ],
)
def test_qgc_params_errors_name_line_field_and_value(text: str, message: str) -> None:
    with pytest.raises(ParamFileError) as info:
        parse_qgc_params(text, "q.params")
    assert str(info.value).startswith(message)
