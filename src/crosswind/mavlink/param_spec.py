"""One tunable of the parameter protocol: its name rule, range and type, and the single
precision PARAM_VALUE carries (used by the server, its store and the .param files)."""

from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass

__all__ = ["PARAM_ID_LEN", "ParamSpec", "float32"]

PARAM_ID_LEN = 16
_NAME_RULE = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")


def float32(value: float) -> float:
    """The value as the nearest IEEE single, the precision PARAM_VALUE carries."""
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


@dataclass(frozen=True)
class ParamSpec:
    """One tunable: name <= 16 chars (upper case, digits, '_'), REAL32, range [min, max]."""

    name: str
    default: float
    min: float
    max: float
    unit: str = ""
    description: str = ""
    reboot_required: bool = False
    when_effective: str = "immediately"
    #: a switch, an enumeration or a count: only whole numbers (REAL32 on the wire all the same)
    integer: bool = False

    def __post_init__(self) -> None:
        if not _NAME_RULE.match(self.name):
            raise ValueError(
                f"ParamSpec name {self.name!r}: the rule is 1-{PARAM_ID_LEN} characters of "
                "A-Z, 0-9 and '_', starting with a letter"
            )
        for field_name in ("default", "min", "max"):
            value = getattr(self, field_name)
            if not math.isfinite(value):
                raise ValueError(f"ParamSpec {self.name}: {field_name} {value} is not finite")
        if self.integer and any(v != round(v) for v in (self.default, self.min, self.max)):
            raise ValueError(f"ParamSpec {self.name}: a whole-number parameter needs whole "
                             f"default and bounds, got {self.default}, [{self.min}, {self.max}]")
        if not self.min <= self.default <= self.max:
            raise ValueError(
                f"ParamSpec {self.name}: default {self.default} is outside [{self.min}, {self.max}]"
            )

    def check(self, value: float) -> str | None:
        """None if value is acceptable, else the broken rule (bounds compared as float32)."""
        if not math.isfinite(value):
            return f"{self.name}: {value} is not finite"
        if not float32(self.min) <= value <= float32(self.max):
            return f"{self.name}: {value:g} outside [{self.min:g}, {self.max:g}]"
        if self.integer and value != round(value):
            return f"{self.name}: {value:g} is not a whole number"
        return None
