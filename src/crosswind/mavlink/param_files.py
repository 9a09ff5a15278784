"""Parameter files a ground station reads and writes: Mission Planner .param, QGC .params.

Values go through float32 on the way in and out (all our parameters are REAL32: params.py), so
a file written and read back holds exactly the values the parameter server serves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from crosswind.mavlink.codec import dialect
from crosswind.mavlink.param_spec import PARAM_ID_LEN, float32
from crosswind.mavlink.transport import FileLineError

__all__ = [
    "ParamFileError",
    "format_mp_param",
    "format_qgc_params",
    "parse_mp_param",
    "parse_qgc_params",
]

_REAL32 = dialect.MAV_PARAM_TYPE_REAL32


class ParamFileError(FileLineError):
    """A parameter file line that cannot be read: names the line, the field and the value."""


def _format_value(value: float) -> str:
    """Shortest decimal that reads back as the same float32 (0.1, not 0.100000001; 30, not
    3e+01): plain notation for the magnitudes parameters have, exponent only beyond them."""
    if value == 0.0 or 1e-4 <= abs(value) < 1e9:
        for decimals in range(0, 12):
            text = f"{value:.{decimals}f}"
            if float32(float(text)) == float32(value):
                return text
    for digits in range(1, 10):
        text = f"{value:.{digits}g}"
        if float32(float(text)) == float32(value):
            return text
    return repr(value)


def _parse_number(source: str, line: int, field: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ParamFileError(source, line, field, text, "not a number") from None
    if not math.isfinite(value):
        raise ParamFileError(source, line, field, text, "not finite")
    return value


def _check_name(source: str, line: int, name: str) -> str:
    if not name or len(name) > PARAM_ID_LEN:
        raise ParamFileError(source, line, "name", name, f"must be 1-{PARAM_ID_LEN} characters")
    return name


def format_mp_param(values: Mapping[str, float]) -> str:
    """Mission Planner .param: one `NAME,VALUE` line per parameter, sorted by name."""
    return "".join(f"{name},{_format_value(values[name])}\n" for name in sorted(values))


def parse_mp_param(text: str, source: str = "<param>") -> dict[str, float]:
    """Read a Mission Planner .param file: `NAME,VALUE` (Mission Planner also accepts a space
    or tab instead of the comma); `#` starts a comment; blank lines are ignored."""
    out: dict[str, float] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split(",") if "," in line else line.split()
        if len(parts) != 2:
            raise ParamFileError(source, number, "line", raw, "expected NAME,VALUE")
        name = _check_name(source, number, parts[0].strip())
        out[name] = _parse_number(source, number, "value", parts[1].strip())
    return out


def format_qgc_params(values: Mapping[str, float], system_id: int, component_id: int) -> str:
    """QGroundControl .params: tab-separated `sysid compid name value type` rows."""
    header = (
        f"# Onboard parameters for Vehicle {system_id}\n#\n"
        "# Vehicle-Id Component-Id Name Value Type\n"
    )
    rows = (
        f"{system_id}\t{component_id}\t{name}\t{_format_value(values[name])}\t{_REAL32}\n"
        for name in sorted(values)
    )
    return header + "".join(rows)


def parse_qgc_params(
    text: str, source: str = "<params>", component_id: int | None = None
) -> dict[str, float]:
    """Read a QGC .params file; rows of other components are skipped if component_id is given."""
    out: dict[str, float] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        parts = raw.strip().split("\t")
        if len(parts) != 5:
            raise ParamFileError(
                source, number, "line", raw, f"expected 5 tab-separated fields, got {len(parts)}"
            )
        sysid_text, compid_text, name, value_text, type_text = (p.strip() for p in parts)
        fields_int = []
        for field, item in (("sysid", sysid_text), ("compid", compid_text), ("type", type_text)):
            try:
                fields_int.append(int(item))
            except ValueError:
                raise ParamFileError(source, number, field, item, "not an integer") from None
        if component_id is not None and fields_int[1] != component_id:
            continue
        out[_check_name(source, number, name)] = _parse_number(source, number, "value", value_text)
    return out
