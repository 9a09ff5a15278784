"""TAS against EAS at the site (service/airdata.py): the warning a high runway gets, from
check-config and from the daemon (journal and STATUSTEXT), while the conversion is not made."""

from __future__ import annotations

import asyncio
from dataclasses import replace
from pathlib import Path

import pytest
import yaml
from test_daemon_fakes import AIRCRAFT_FILE, LANDING_FILE, Flight

from crosswind.service import cli
from crosswind.service.airdata import high_site_warning, tas_per_eas
from crosswind.service.daemon import Daemon
from crosswind.service.sdnotify import SdNotifier

RAISE_M = 3_840.0 - 550.0  # the shipped pattern's runway lifted to the field's altitude


def high_landing(tmp_path: Path) -> Path:
    data = yaml.safe_load(LANDING_FILE.read_text())
    data["origin"]["alt_amsl_m"] += RAISE_M
    data["runway"]["alt_amsl_m"] += RAISE_M
    for wp in data["waypoints"].values():
        wp["alt_amsl_m"] += RAISE_M
    path = tmp_path / "high.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_tas_per_eas_follows_the_isa_troposphere() -> None:
    assert tas_per_eas(0.0) == 1.0
    assert tas_per_eas(550.0) == pytest.approx(1.027, abs=0.001)
    assert tas_per_eas(3_840.0) == pytest.approx(1.213, abs=0.001)
    with pytest.raises(ValueError, match=r"alt_amsl_m: 20000\.0: must be within"):
        tas_per_eas(20_000.0)


def test_only_a_high_runway_is_warned_about_in_a_statustext_that_fits() -> None:
    assert high_site_warning(550.0) is None  # the default site: 3 %
    assert high_site_warning(900.0) is None
    text = high_site_warning(3_840.0)
    assert text is not None and len(text) <= 150
    assert "3840 m AMSL: TAS = 1.21 x EAS" in text and "operations section 3" in text


def test_check_config_warns_about_a_high_runway_and_still_passes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    landing = high_landing(tmp_path)
    cfg = tmp_path / "crosswind.yaml"
    cfg.write_text(yaml.safe_dump({"mavlink": {"connection": "udpin:127.0.0.1:14551"},
                                   "landing": {"pattern": str(landing),
                                               "aircraft": str(AIRCRAFT_FILE)},
                                   "state_dir": str(tmp_path / "state")}))
    assert cli.main(["check-config", "--config", str(cfg)]) == 0
    out = capsys.readouterr()
    assert ": OK: " in out.out
    assert "warning: runway 3840 m AMSL: TAS = 1.21 x EAS" in out.err


def test_the_daemon_tells_the_ground_station_about_a_high_runway(tmp_path: Path) -> None:
    landing = high_landing(tmp_path)

    async def scenario() -> None:
        f = Flight(tmp_path)
        f.daemon = Daemon(replace(f.daemon.config, landing_file=landing), transport=f.transport,
                          notifier=SdNotifier(""), now=f.clock)
        await f.start()
        await f.fly(1.5)
        assert any("TAS = 1.21 x EAS" in t for t in f.plane.statustexts())
        assert await f.stop() == 0

    asyncio.run(scenario())
