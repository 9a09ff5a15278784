"""Every output file is replaced atomically: a write that fails part-way (here the file size
limit, RLIMIT_FSIZE with SIGXFSZ ignored, as `(trap '' XFSZ; ulimit -f N; cmd)`) leaves the
file it would have replaced as it was, and no temp file behind.

The limit applies to this test process only while a ``file_size_limit`` block runs; the code
under test writes nothing else meanwhile (capsys keeps prints in memory)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import pathlib
import resource
import signal
import stat
import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import pytest

from crosswind.atomicfile import (
    atomic_savefig,
    atomic_write_bytes,
    atomic_write_text,
    figure_format,
    figure_path,
)
from crosswind.service.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
TABLE6 = ROOT / "config" / "landing" / "paper_table6.yaml"
DEMO = ROOT / "config" / "scenarios" / "demo_ll_3ms.yaml"
OLD = b"GOOD OLD CONTENT\n"


@contextlib.contextmanager
def file_size_limit(limit: int) -> Iterator[None]:
    """Writes beyond ``limit`` bytes fail with EFBIG (File too large) inside the block."""
    old_limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, old_limit[1]))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_limit)
        signal.signal(signal.SIGXFSZ, old_handler)


def _no_temp_files(directory: pathlib.Path) -> bool:
    return not [p for p in directory.iterdir() if p.name.endswith(".tmp")]


def _good(path: pathlib.Path, data: bytes = OLD) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


# --- the helpers ---------------------------------------------------------------------------------


def test_a_failed_write_keeps_the_old_file_and_names_it(tmp_path: pathlib.Path) -> None:
    target = _good(tmp_path / "f.txt")
    with file_size_limit(1000), pytest.raises(OSError, match="File too large") as err:
        atomic_write_text(target, "x" * 5000)
    assert err.value.filename == str(target)
    assert target.read_bytes() == OLD
    assert _no_temp_files(tmp_path)


def test_an_existing_file_keeps_its_mode_and_a_new_output_gets_the_umask(
        tmp_path: pathlib.Path) -> None:
    kept = _good(tmp_path / "kept")
    kept.chmod(0o640)
    atomic_write_bytes(kept, b"new", new_mode=None)
    assert stat.S_IMODE(kept.stat().st_mode) == 0o640 and kept.read_bytes() == b"new"
    umask = os.umask(0o022)
    os.umask(umask)
    atomic_write_bytes(tmp_path / "public", b"x", new_mode=None)
    assert stat.S_IMODE((tmp_path / "public").stat().st_mode) == 0o666 & ~umask
    atomic_write_bytes(tmp_path / "private", b"x")  # state files: private, as before
    assert stat.S_IMODE((tmp_path / "private").stat().st_mode) == 0o600


def test_savefig_takes_the_format_from_the_suffix_and_refuses_an_unknown_one(
        tmp_path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure()
    try:
        assert atomic_savefig(fig, tmp_path / "a.svg").read_bytes().lstrip().startswith(b"<?xml")
        png = atomic_savefig(fig, tmp_path / "noext")
        assert png == tmp_path / "noext.png" and png.read_bytes()[:4] == b"\x89PNG"
        with pytest.raises(ValueError, match=r"unsupported figure format 'txt'.*\.png"):
            atomic_savefig(fig, tmp_path / "a.txt")
        assert not (tmp_path / "a.txt").exists()
    finally:
        plt.close(fig)
    assert figure_format(pathlib.Path("x.PNG")) == "png"
    assert figure_path(pathlib.Path("d/x")) == pathlib.Path("d/x.png")


def test_a_failed_figure_write_keeps_the_old_figure(tmp_path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    target = _good(tmp_path / "f.png")
    fig = plt.figure()
    try:
        with file_size_limit(1000), pytest.raises(OSError):
            atomic_savefig(fig, target)
    finally:
        plt.close(fig)
    assert target.read_bytes() == OLD and _no_temp_files(tmp_path)


# --- every writer ---------------------------------------------------------------------------------


def _records() -> list[dict[str, Any]]:
    window = {"truth": {"lateral_m": 1.0, "height_m": 1.0, "airspeed_mps": 0.5}}
    return [{"key": f"x3/ll/{i}", "mode": "ll", "crosswind_mps": 3.0, "field": False,
             "index": i, "decision": "land", "window": window, "go_arounds": 0,
             "crashed": False, "saturated_s": 10.0, "airborne_s": 100.0, "wall_s": 1.0}
            for i in range(3)]


@pytest.mark.parametrize(("name", "limit"), [("summary.md", 100), ("rates.png", 2000)])
def test_write_summary_keeps_the_old_file_when_a_write_fails(
        tmp_path: pathlib.Path, name: str, limit: int) -> None:
    from crosswind.sim.campaign_summary import write_summary

    target = _good(tmp_path / name)
    with file_size_limit(limit), pytest.raises(OSError):
        write_summary(_records(), tmp_path)
    assert target.read_bytes() == OLD and _no_temp_files(tmp_path)


def test_update_doc_keeps_every_hand_written_line_when_the_write_fails(
        tmp_path: pathlib.Path) -> None:
    from crosswind.sim.campaign_summary import update_doc

    doc = tmp_path / "mydoc.md"
    text = "# My doc\n" + "".join(f"line {i} of precious hand-written notes\n"
                                  for i in range(1, 1600))
    doc.write_text(text)
    assert len(text) > 60_000
    with file_size_limit(40_960), pytest.raises(OSError):
        update_doc(doc, "c2", "<!-- BEGIN campaign c2 -->\nnew\n<!-- END campaign c2 -->")
    assert doc.read_text() == text and _no_temp_files(tmp_path)


def test_the_copied_doc_figure_is_kept_when_the_copy_fails(tmp_path: pathlib.Path) -> None:
    from crosswind.sim.campaign import CampaignSpec
    from crosswind.sim.cmd_campaign import _document

    plot = tmp_path / "out" / "c2" / "rates.png"
    _good(plot, b"\x89PNG" + bytes(5000))
    doc = _good(tmp_path / "docs" / "campaigns.md", b"# Landing campaigns\n")
    figure = _good(tmp_path / "docs" / "figures" / "c2.png")
    args = argparse.Namespace(doc=str(doc), out=str(plot.parent), crosswind="3", workers=1)
    spec = CampaignSpec(modes=("ll",), crosswinds_mps=(3.0,), runs=3)
    with file_size_limit(1000), pytest.raises(OSError):
        _document(args, spec, _records(), plot)
    assert figure.read_bytes() == OLD and _no_temp_files(figure.parent)
    assert doc.read_bytes() == b"# Landing campaigns\n"


def test_the_campaign_command_reports_a_failed_doc_write_and_keeps_the_doc(
        tmp_path: pathlib.Path) -> None:
    """The audit's reproduction, through the real command line: exit 1, one clear line, no
    traceback, the 60 KB doc whole."""
    doc = tmp_path / "mydoc.md"
    text = "# My doc\n" + "".join(f"line {i} of precious hand-written notes\n"
                                  for i in range(1, 1600))
    doc.write_text(text)

    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (40_960, resource.RLIM_INFINITY))

    proc = subprocess.run(
        [sys.executable, "-m", "crosswind.service.cli", "campaign", "--runs", "1", "--modes",
         "straight", "--crosswind", "0", "--duration", "10", "--quiet", "--out",
         str(tmp_path / "c2"), "--doc", str(doc)],
        capture_output=True, text=True, timeout=300, preexec_fn=limited)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"cannot write {doc}: File too large" in proc.stderr
    assert doc.read_text() == text and _no_temp_files(tmp_path)
    assert (tmp_path / "c2" / "results.jsonl").read_text().count("\n") == 1  # the run is kept


def test_campaign_manifest_and_results_survive_a_failed_rewrite(tmp_path: pathlib.Path) -> None:
    from crosswind.sim.campaign import CampaignError, CampaignSpec, _prepare

    spec = CampaignSpec(modes=("ll",), crosswinds_mps=(3.0,), runs=3)
    manifest = tmp_path / "campaign.json"
    manifest.write_text(json.dumps(spec.manifest()))
    results = tmp_path / "results.jsonl"
    lines = "".join(json.dumps(r) + "\n" for r in _records())
    results.write_text(lines + '{"torn')
    with file_size_limit(len(lines) - 10), pytest.raises(CampaignError,
                                                          match=r"cannot write .*results"):
        _prepare(tmp_path, spec, resume=True)
    assert results.read_text() == lines + '{"torn' and _no_temp_files(tmp_path)
    with file_size_limit(20), pytest.raises(CampaignError,
                                            match=r"cannot write .*campaign\.json"):
        _prepare(tmp_path, spec, resume=True)
    assert json.loads(manifest.read_text()) == spec.manifest()


def test_params_doc_write_keeps_the_old_reference(tmp_path: pathlib.Path) -> None:
    from crosswind.service import docgen

    target = _good(tmp_path / docgen.PARAMETERS_FILE)
    with file_size_limit(1000), pytest.raises(OSError):
        docgen.write_docs(tmp_path, ROOT / "config" / "crosswind.yaml")
    assert target.read_bytes() == OLD and _no_temp_files(tmp_path)


def test_plan_plot_keeps_the_old_png_and_exits_1(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = _good(tmp_path / "good.png")
    with file_size_limit(1000):
        rc = main(["plan", "--config", str(TABLE6), "--plot", str(target)])
    assert rc == 1
    assert f"cannot write {target}: File too large" in capsys.readouterr().err
    assert target.read_bytes() == OLD and _no_temp_files(tmp_path)


@pytest.fixture(scope="module")
def short_flight() -> Any:
    from crosswind.sim.runner import run_scenario
    from crosswind.sim.scenario import load_scenario

    return run_scenario(dataclasses.replace(load_scenario(DEMO), duration_s=8.0))


def test_sim_plots_keep_the_old_png(tmp_path: pathlib.Path, short_flight: Any) -> None:
    from crosswind.sim.plots import write_plots

    target = _good(tmp_path / "track.png")
    with file_size_limit(1000), pytest.raises(OSError):
        write_plots(short_flight, tmp_path)
    assert target.read_bytes() == OLD and _no_temp_files(tmp_path)


DEMO_OUTPUTS = ["report.txt", "report.json", "track.png"]  # in the order they are written


@pytest.mark.parametrize("name", DEMO_OUTPUTS)
def test_demo_outputs_keep_the_old_file_and_exit_1(
        tmp_path: pathlib.Path, short_flight: Any, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str], name: str) -> None:
    from crosswind.sim import demo

    def fake_demo(*_args: Any, **_kwargs: Any) -> demo.DemoResult:
        return demo.DemoResult(flight=short_flight, wall_s=1.0)

    monkeypatch.setattr(demo, "run_demo", fake_demo)
    assert main(["demo", "--out", str(tmp_path / "ref")]) == 0
    sizes = [(tmp_path / "ref" / n).stat().st_size for n in DEMO_OUTPUTS]
    k = DEMO_OUTPUTS.index(name)
    limit = max(sizes[:k], default=0) + 1  # room for the files before, not for this one
    assert limit <= sizes[k]
    target = _good(tmp_path / "out" / name)
    with file_size_limit(limit):
        rc = main(["demo", "--out", str(tmp_path / "out")])
    assert rc == 1
    assert f"cannot write {target}: File too large" in capsys.readouterr().err
    assert target.read_bytes() == OLD and _no_temp_files(target.parent)
