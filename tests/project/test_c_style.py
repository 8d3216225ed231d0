"""The C sources follow the top-level .clang-format, as the Python ones follow ruff: the clang-format
pinned in pyproject.toml's test extra finds nothing to change in any tracked .c or .h file."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[2]
PINNED = "23.1.3"
"""pyproject.toml's clang-format: another version may lay the same style out differently."""


def clang_format() -> str:
    """The environment's clang-format (the PyPI wheel's), else the one on PATH."""
    beside = Path(sys.executable).with_name("clang-format")
    found = str(beside) if beside.exists() else shutil.which("clang-format")
    if found is None:
        pytest.skip("clang-format is not installed (pip install -e '.[test]')")
    return found


def unformatted(files: list[str], cwd: Path) -> tuple[list[str], str]:
    """The files of ``files`` that clang-format would change under ``cwd``'s .clang-format, and
    what it said."""
    result = subprocess.run([clang_format(), "--dry-run", "--Werror", *files], cwd=cwd, capture_output=True,
                            text=True)
    named = sorted({line.split(":", 1)[0] for line in result.stderr.splitlines() if ": error: " in line})
    assert (result.returncode != 0) == bool(named), result.stderr
    return named, result.stderr


def test_the_pinned_clang_format_runs():
    version = subprocess.run([clang_format(), "--version"], capture_output=True, text=True, check=True).stdout
    assert f"clang-format version {PINNED}" in version, version


def test_every_tracked_c_source_is_formatted():
    listed = subprocess.run(["git", "ls-files", "*.c", "*.h"], cwd=REPOSITORY, capture_output=True, text=True,
                            check=True).stdout.split()
    assert len(listed) >= 30 and "components/fmu_native/fmu_core.c" in listed
    named, said = unformatted(listed, REPOSITORY)
    assert named == [], f"not formatted as .clang-format says (clang-format -i them): {', '.join(named)}\n{said}"


def test_the_check_names_a_file_that_is_not_formatted(tmp_path):
    shutil.copy(REPOSITORY / ".clang-format", tmp_path)
    (tmp_path / "tidy.c").write_text("int one(void) { return 1; }\n")
    (tmp_path / "untidy.c").write_text("int  one( void ){\nreturn 1;}\n")
    named, said = unformatted(["tidy.c", "untidy.c"], tmp_path)
    assert named == ["untidy.c"], said
