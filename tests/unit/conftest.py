"""Fixtures shared by the unit tests."""

from __future__ import annotations

import pathlib

import pytest
import yaml

from crosswind.guidance.landing.spec import LandingSpec
from crosswind.guidance.landing.spec_mapping import spec_from_mapping

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def spec() -> LandingSpec:
    """The paper's Table 6 landing (config/landing/paper_table6.yaml); frozen, so shared."""
    return spec_from_mapping(yaml.safe_load(
        (ROOT / "config" / "landing" / "paper_table6.yaml").read_text()))
