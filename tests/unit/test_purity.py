"""crosswind.guidance must stay pure: no I/O, asyncio, MAVLink, clocks or logging."""

from __future__ import annotations

import ast
import pathlib

import crosswind.guidance

FORBIDDEN = {
    "asyncio", "socket", "pymavlink", "mavsdk", "logging", "time", "datetime", "os",
    "sys", "io", "subprocess", "threading", "random", "serial", "yaml", "json",
    "crosswind.mavlink", "crosswind.service", "crosswind.sim", "crosswind_sitl",
}

PACKAGE_DIR = pathlib.Path(crosswind.guidance.__file__).parent


def _imports(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _forbidden(name: str) -> bool:
    return any(name == f or name.startswith(f + ".") for f in FORBIDDEN)


def test_guidance_modules_exist() -> None:
    assert len(list(PACKAGE_DIR.rglob("*.py"))) >= 3


def test_guidance_imports_nothing_from_io() -> None:
    offenders = {
        str(p.relative_to(PACKAGE_DIR)): sorted(n for n in _imports(p) if _forbidden(n))
        for p in PACKAGE_DIR.rglob("*.py")
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert offenders == {}


def test_detector_catches_a_forbidden_import(tmp_path: pathlib.Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("import asyncio\nfrom pymavlink import mavutil\nimport math\n")
    assert sorted(n for n in _imports(bad) if _forbidden(n)) == ["asyncio", "pymavlink"]


SITL_DIR = PACKAGE_DIR.parents[1].parent / "sitl" / "crosswind_sitl"
#: the only piece of the product the plant may use: a YAML loader, not code under test
PLANT_MAY_IMPORT = {"crosswind.yamlfile"}


def test_the_plant_imports_nothing_of_the_code_it_tests() -> None:
    # The L1 baseline, the estimator and the autopilot are the plant's own: sharing the
    # guidance, the MAVLink layers or the daemon would let a bug agree with itself.
    assert SITL_DIR.is_dir(), SITL_DIR
    offenders = {
        str(p.relative_to(SITL_DIR)): sorted(
            n for n in _imports(p)
            if (n == "crosswind" or n.startswith("crosswind.")) and n not in PLANT_MAY_IMPORT)
        for p in SITL_DIR.rglob("*.py")
    }
    assert {k: v for k, v in offenders.items() if v} == {}
