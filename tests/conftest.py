"""Shared fixtures: the project's FMUs, built once per test session from the current sources."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("default", max_examples=100, deadline=None)
settings.register_profile("long", max_examples=3000, deadline=None)  # HYPOTHESIS_PROFILE=long
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """A folder with every built-in FMU, built by ``nacpg_cosim.components.build`` for this session: the
    native ones at the top (``NACPG.fmu``, ...), the pythonfmu ones under ``python/``."""
    from nacpg_cosim.components.build import build_all

    out = tmp_path_factory.mktemp("fmus")
    build_all(out)
    return out


@pytest.fixture(params=["native", "python"])
def flavour_dir(request, fmu_dir) -> Path:
    """The folder of one flavour's NACPG.fmu, HopfCPG.fmu and RoboticFish.fmu: a test that takes
    it runs on both."""
    return fmu_dir if request.param == "native" else fmu_dir / "python"


@pytest.fixture(params=["default", "ignored"])
def sigint(request):
    """SIGINT's disposition: Python's, or ignored, as in a background job of a shell script
    (``orchestrate run ... &``), where SIGTERM made a TypeError ('Handlers' object is not callable)."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if request.param == "ignored" else None
    yield signal.getsignal(signal.SIGINT)
    if previous is not None:
        signal.signal(signal.SIGINT, previous)


_SESSION: dict[str, int] = {}


def pytest_sessionfinish(session, exitstatus) -> None:
    _SESSION["status"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config) -> None:
    """A session that loaded pythonfmu FMUs ends without interpreter teardown, which their
    wrapper can crash (see nacpg_cosim.orchestration.pythonfmu_exit); coverage data is saved first."""
    from nacpg_cosim.orchestration.pythonfmu_exit import end_process, pythonfmu_loaded

    if "status" in _SESSION and pythonfmu_loaded():
        end_process(_SESSION["status"])
