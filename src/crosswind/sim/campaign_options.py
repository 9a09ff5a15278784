"""The campaign's command-line values (``--set``, ``--plant``, ``--crosswind``) read into what
CampaignSpec holds; a bad one is a CampaignError naming the option and the text given."""

from __future__ import annotations

import math
from collections.abc import Sequence

from crosswind.sim.campaign import CampaignError, PlantValue, nest_plant
from crosswind.sim.scenario import ScenarioError, check_plant_overrides

MAX_CROSSWINDS = 1000
"""More crosswind steps than any campaign flies (each is ``runs`` x modes landings): a larger
range is a typo in start:stop:step, refused before its list is built."""


def parse_parameters(items: Sequence[str]) -> tuple[tuple[str, float], ...]:
    """``--set NAME=VALUE`` options, e.g. CW_BALK_ROLL=4 (names and ranges are checked when
    the first run builds its scenario, against the parameter table). CW_PAT_MODE is refused:
    the campaign flies each of --modes in turn, which would silently override it."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not sep or not name or not math.isfinite(value):
            raise CampaignError(f"--set: {item!r}: must be NAME=NUMBER, e.g. CW_BALK_ROLL=4")
        if name == "CW_PAT_MODE":  # one source for the mode, as in a scenario file
            raise CampaignError(f"--set: {item!r}: the pattern mode is set by --modes (each "
                                "mode is flown in turn), not by --set")
        out[name] = value
    return tuple(sorted(out.items()))


def parse_plant(items: Sequence[str]) -> tuple[tuple[str, PlantValue], ...]:
    """``--plant KEY=VALUE`` options: a dotted key into the plant's configuration (the file's
    name first: aircraft, wind, autopilot, sensors, estimator, ...) and a number or true /
    false, e.g. autopilot.params.DIFF_THR_MAX=0.4 or wind.turbulence_scale.p=0. Whether the
    key exists is checked against the plant's configuration before anything is flown."""
    out: dict[str, PlantValue] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        parts = key.split(".")
        bad = CampaignError(f"--plant: {item!r}: must be KEY=VALUE with a dotted KEY, e.g. "
                            "autopilot.params.DIFF_THR_MAX=0.4")
        if not sep or len(parts) < 2 or not all(p.strip() == p and p for p in parts):
            raise bad
        value: PlantValue
        if text.strip().lower() in ("true", "false"):
            value = text.strip().lower() == "true"
        else:
            try:
                value = float(text)
            except ValueError:
                raise CampaignError(f"--plant: {item!r}: the value must be a number or true / "
                                    "false") from None
            if not math.isfinite(value):
                raise CampaignError(f"--plant: {item!r}: the value must be finite")
        if any(k != key and (k.startswith(key + ".") or key.startswith(k + ".")) for k in out):
            raise CampaignError(f"--plant: {key}: overlaps another --plant key")
        out[key] = value
    try:
        check_plant_overrides(nest_plant(tuple(out.items())))
    except ScenarioError as exc:
        raise CampaignError(f"--plant: {exc}") from None
    return tuple(sorted(out.items()))


def parse_crosswinds(text: str) -> tuple[float, ...]:
    """'0:6:1' (start:stop:step, stop included), '3' or '0,3,5.5' -> speeds in m/s."""
    bad = CampaignError(f"--crosswind: {text!r}: must be start:stop:step, a speed or a comma "
                        "list of speeds (m/s)")
    try:
        parts = [float(p) for p in text.replace(":", ",").split(",")]
    except ValueError:
        raise bad from None
    if not all(math.isfinite(p) for p in parts):
        raise CampaignError(f"--crosswind: {text!r}: every number must be finite")
    if ":" not in text:
        if len(parts) > MAX_CROSSWINDS:
            raise CampaignError(f"--crosswind: {len(parts)} speeds: at most {MAX_CROSSWINDS}")
        return tuple(parts)
    if len(parts) != 3:
        raise bad
    lo, hi, step = parts
    if not step > 0 or hi < lo:
        raise CampaignError(f"--crosswind: {text!r}: start:stop:step needs step > 0 and "
                            "stop >= start")
    steps = (hi - lo) / step + 1e-9  # counted before the list is built: 0:1e9:1e-9 is 1e18
    if not steps < MAX_CROSSWINDS:
        count = f"{math.floor(steps) + 1}" if steps < 1e6 else f"{steps + 1:.3g}"
        raise CampaignError(f"--crosswind: {text!r}: {count} speeds: at most "
                            f"{MAX_CROSSWINDS}; use a larger step")
    n = math.floor(steps) + 1
    return tuple(round(lo + k * step, 6) for k in range(n))


__all__ = ["MAX_CROSSWINDS", "parse_crosswinds", "parse_parameters", "parse_plant"]
