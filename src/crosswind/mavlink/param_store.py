"""The parameter store: the values set by a ground station, an import or an earlier run,
one JSON file written atomically; a corrupt file is moved aside, one that cannot be read at
all stops the daemon (its CW_ENABLE cannot be known)."""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Mapping
from pathlib import Path

from crosswind.atomicfile import atomic_write_text
from crosswind.mavlink.param_spec import ParamSpec, float32

__all__ = ["ParamStore", "ParamStoreCorrupt", "ParamStoreError", "accept_stored"]

_log = logging.getLogger(__name__)

_FORMAT = "crosswind-params"


class ParamStoreError(RuntimeError):
    """The parameter file exists but cannot be read (not merely corrupt): fatal at start."""


class ParamStoreCorrupt(ValueError):
    """The file reads, but is not a parameter store; the message says why."""


class ParamStore:
    """JSON file of {name: value}; written atomically, a corrupted file is moved aside."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.last_error: str | None = None

    def read(self) -> dict[str, float]:
        """The stored values, without side effects: {} if there is no file,
        ParamStoreCorrupt if its content is not a store, ParamStoreError if it cannot be read
        at all (a directory, no permission, an I/O error). A number no double holds reads as
        inf, for the acceptance rule to refuse by name."""
        try:
            raw = self.path.read_bytes()
        except FileNotFoundError:
            return {}
        except OSError as exc:
            raise ParamStoreError(f"{self.path}: cannot read: {exc.strerror or exc}") from None
        try:
            doc = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError:
            raise ParamStoreCorrupt("not UTF-8 text") from None
        except ValueError as exc:  # json.JSONDecodeError
            raise ParamStoreCorrupt(str(exc)) from None
        if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
            raise ParamStoreCorrupt(f"'format' is not {_FORMAT!r}")
        values = doc.get("values")
        if not isinstance(values, dict):
            raise ParamStoreCorrupt("'values' is not an object")
        out: dict[str, float] = {}
        for name, value in values.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParamStoreCorrupt(f"value of {name!r} is {value!r}, not a number")
            try:
                out[str(name)] = float(value)
            except OverflowError:  # an integer literal of 400 digits
                out[str(name)] = math.inf if value > 0 else -math.inf
        return out

    def load(self) -> dict[str, float]:
        """read(), except that a corrupt file is renamed to `<name>.corrupt-N` (never
        overwritten) and reported in `last_error`, and {} is returned so the defaults are
        used. A file that cannot be read at all still raises ParamStoreError: the stored
        values (a CW_ENABLE 0 among them) cannot be known, so the defaults must not fly."""
        self.last_error = None
        try:
            return self.read()
        except ParamStoreCorrupt as exc:
            aside = self._move_aside()
            self.last_error = (f"{self.path}: unreadable, kept as {aside.name}; using "
                               f"defaults ({exc})")
            _log.error("%s", self.last_error)
            return {}

    def _move_aside(self) -> Path:
        n = 0
        while True:
            aside = self.path.with_name(f"{self.path.name}.corrupt-{n}")
            if not aside.exists():
                os.replace(self.path, aside)
                return aside
            n += 1

    def save(self, values: Mapping[str, float]) -> None:
        """Write temp file in the same directory, fsync, rename over, fsync the directory:
        a crash at any point leaves either the old or the new file, never a mix."""
        text = json.dumps({"format": _FORMAT, "values": dict(values)}, indent=1, sort_keys=True)
        atomic_write_text(self.path, text + "\n")


def accept_stored(specs: Mapping[str, ParamSpec], stored: Mapping[str, float], path: Path
                  ) -> tuple[dict[str, float], list[str]]:
    """The stored values a server takes (as singles), and why each other one is not: the one
    acceptance rule of the daemon and of `crosswind params`, so export shows what is flown."""
    accepted: dict[str, float] = {}
    warnings: list[str] = []
    for name, value in stored.items():
        spec = specs.get(name)
        # checked as a double: float32() of a value beyond FLT_MAX would raise
        problem = "unknown parameter" if spec is None else spec.check(value)
        if problem:
            warnings.append(f"{path}: {name}={value:g}: {problem}; default used")
        else:
            accepted[name] = float32(value)
    return accepted, warnings
