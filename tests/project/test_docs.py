"""The docs stand alone: generated tables equal the FMUs' model descriptions, every path resolves."""

from __future__ import annotations

import ast
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("doc_tables", REPOSITORY / "docs" / "tables.py")
tables = sys.modules["doc_tables"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tables)

pytestmark = pytest.mark.integration


def fmus_of(folder: Path) -> dict[str, Path]:
    """The FMU file of each table's built-in name, found in ``folder``'s layout."""
    return {table.fmu: folder / f"{table.fmu}.fmu" for table in tables.TABLES}


def tracked(*patterns: str) -> list[Path]:
    listed = subprocess.run(["git", "ls-files", *patterns], cwd=REPOSITORY, capture_output=True, text=True,
                            check=True).stdout.split()
    return [REPOSITORY / name for name in listed]


def test_every_readme_table_is_the_one_generated_from_the_model_description(fmu_dir):
    assert tables.differences(tables.rendered(fmus_of(fmu_dir))) == []


def test_one_table_serves_every_flavour(fmu_dir):
    for table in tables.TABLES:
        native = fmu_dir / f"{table.fmu.removeprefix('python/')}.fmu"
        assert tables.render(native, table.causalities) == tables.render(fmu_dir / f"{table.fmu}.fmu",
                                                                           table.causalities)


def test_a_changed_cell_is_found_and_named(fmu_dir, tmp_path):
    for table in tables.TABLES:
        copy = tmp_path / table.readme
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text((REPOSITORY / table.readme).read_text())
    readme = tmp_path / "components/fish_fmu/README.md"
    readme.write_text(readme.read_text().replace("| head.mass | parameter | fixed | Real | kg | 1.41 |",
                                                 "| head.mass | parameter | fixed | Real | kg | 1.5 |"))
    problems = tables.differences(tables.rendered(fmus_of(fmu_dir), tmp_path))
    assert problems == ["components/fish_fmu/README.md: the table 'RoboticFish parameters' differs from the "
                        "model description of python/RoboticFish.fmu; run python docs/tables.py"]
    with pytest.raises(ValueError, match="no markers for the table 'NACPG variables'"):
        tables.replace_table("no table here", "NACPG variables", "")


LINK = re.compile(r"\]\(([^)#\s]+)")
REPO_PATH = re.compile(r"\b((?:components|docs|tests|orchestration|rl|benchmarks|scenarios)/[\w./*{},-]*[\w*}])")


def test_every_link_and_path_in_the_docs_and_docstrings_is_a_file_of_the_repository():
    missing = []
    for document in tracked("*.md"):
        for target in LINK.findall(document.read_text()):
            if "://" not in target and not (document.parent / target).exists():
                missing.append(f"{document.relative_to(REPOSITORY)}: link {target}")
    for source in tracked("*.md", "*.py", "*.c", "*.h"):
        for path in REPO_PATH.findall(source.read_text()):
            if "*" in path or "{" in path:  # a pattern, such as tests/test_fish_*.py
                continue
            if not (REPOSITORY / path).exists() and not (REPOSITORY / path).with_suffix(".py").exists():
                missing.append(f"{source.relative_to(REPOSITORY)}: {path}")
    assert not missing, "\n".join(missing)


ANCHORED_LINK = re.compile(r"\]\(([^)#\s]*)#([^)\s]+)\)")


def heading_anchors(document: Path) -> set[str]:
    """The anchors GitHub gives a Markdown file's headings: lower case, punctuation but - and _
    dropped, spaces as -, a repeated one suffixed -1, -2, ...; code blocks hold no headings."""
    text = re.sub(r"^```.*?^```", "", document.read_text(), flags=re.S | re.M)
    anchors: set[str] = set()
    for heading in re.findall(r"^#+\s+(.+?)\s*$", text, flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")
        repeat = next(n for n in range(len(anchors) + 1) if (f"{slug}-{n}" if n else slug) not in anchors)
        anchors.add(f"{slug}-{repeat}" if repeat else slug)
    return anchors


def test_every_link_to_a_heading_finds_it():
    broken = []
    for document in tracked("*.md"):
        for target, fragment in ANCHORED_LINK.findall(document.read_text()):
            page = document.parent / target if target else document
            if "://" not in target and page.suffix == ".md" and fragment not in heading_anchors(page):
                broken.append(f"{document.relative_to(REPOSITORY)}: link {target}#{fragment}")
    assert not broken, "\n".join(broken)
    assert heading_anchors(REPOSITORY / "docs" / "orchestrate.md") >= {
        "fmi-30-arrays-binary-and-enumerations", "the-papers-scenarios", "sweeps"}


def test_no_file_cites_notes_outside_the_repository():
    cited = [f"{source.relative_to(REPOSITORY)}: {name}"
             for source in tracked("*.md", "*.py", "*.c", "*.h", "*.yaml", "*.toml")
             if source != Path(__file__).resolve()
             for name in re.findall(r"FISH_MODEL\.md|NACPG_NOTES|FMI_NOTES|STYLE\.md|\.\./shared|/work/shared",
                                    source.read_text())]
    assert not cited, "\n".join(cited)


FENCED_BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", flags=re.S | re.M)
CODE_SPAN = re.compile(r"(`+)(.+?)\1", flags=re.S)
HEADING = re.compile(r"^#+ .*$", flags=re.M)
EXAMPLE_LINE = re.compile(r"^[ \t]+(\S.*)$", flags=re.M)
VENV_COMMAND = re.compile(r"(?:\$ )?(?:python|pytest|orchestrate|cpg-rl|coverage) \S")
"""A command of the venv with an argument; the bare word (`orchestrate`, a master) names the tool."""
ACTIVATION = ".venv/bin/activate"


def blanked(text: str, pattern: re.Pattern) -> str:
    """``text`` with ``pattern``'s matches overwritten by spaces, so offsets still point into ``text``."""
    return pattern.sub(lambda match: re.sub(r"[^\n]", " ", match.group()), text)


def commands_to_type(text: str, docstring: bool = False) -> list[tuple[int, str]]:
    """Where ``text`` tells the reader to type something, with its offset: each line of a fenced
    block that is not Python and each code span outside headings (a heading names a command; it
    does not give one); in a docstring, each indented example line and each span that runs a
    script (``python ...``: the others name the tool the benchmark measures)."""
    commands = [(block.start(2) + line.start(), line.group().strip())
                for block in FENCED_BLOCK.finditer(text) if block.group(1) != "python"
                for line in re.finditer(r"^.+$", block.group(2), flags=re.M)]
    prose = blanked(blanked(text, FENCED_BLOCK), HEADING)
    commands += [(span.start(2), span.group(2).strip()) for span in CODE_SPAN.finditer(prose)
                 if not docstring or span.group(2).startswith("python ")]
    if docstring:
        commands += [(line.start(1), line.group(1)) for line in EXAMPLE_LINE.finditer(prose)]
    return sorted(commands)


def first_venv_command_before_activation(text: str, docstring: bool = False) -> str | None:
    """The first command run from the project's venv (python, pytest, orchestrate, cpg-rl,
    coverage) written bare, not as .venv/bin/..., before ``text`` says to activate the venv."""
    activation = text.find(ACTIVATION)
    for offset, command in commands_to_type(text, docstring):
        if VENV_COMMAND.match(command) and (activation < 0 or offset < activation):
            return command
    return None


def test_every_command_in_the_docs_runs_in_the_venv_the_readme_sets_up():
    """A fresh clone never activates .venv unless told: `python benchmarks/fish_gaits.py` in a page
    that has not said so fails with ModuleNotFoundError. Every page and benchmark docstring either
    writes .venv/bin/... or says to activate the venv before its first bare command."""
    bare = [f"{document.relative_to(REPOSITORY)}: {command}" for document in tracked("*.md")
            if (command := first_venv_command_before_activation(document.read_text()))]
    for script in tracked("benchmarks/*.py", "docs/*.py"):
        docstring = ast.get_docstring(ast.parse(script.read_text())) or ""
        if command := first_venv_command_before_activation(docstring, docstring=True):
            bare.append(f"{script.relative_to(REPOSITORY)}: {command}")
    assert not bare, "\n".join(bare)


def test_a_bare_command_counts_only_before_the_activation_and_outside_headings():
    setup = "```sh\npython3 -m venv .venv && . .venv/bin/activate\n```\n"
    assert first_venv_command_before_activation("Run `cpg-rl train --seed 0`.\n" + setup) == "cpg-rl train --seed 0"
    assert first_venv_command_before_activation(setup + "Run `cpg-rl train --seed 0`.\n") is None
    assert first_venv_command_before_activation("```sh\n$ pytest -q tests\n```\n") == "$ pytest -q tests"
    assert first_venv_command_before_activation("# `orchestrate run`\n`.venv/bin/orchestrate run x.yaml`\n") is None
    assert first_venv_command_before_activation("```python\npython = 1\n```\n`python/NACPG.fmu`\n") is None
    assert first_venv_command_before_activation("Usage:\n\n    python bench/x.py\n", docstring=True) == \
        "python bench/x.py"
    assert first_venv_command_before_activation("Times ``orchestrate sweep``.", docstring=True) is None
    assert first_venv_command_before_activation("`orchestrate` is the master; `pytest` tests it.\n") is None


def test_ci_run_in_a_checkout_keeps_its_venv(tmp_path):
    """`bash .ci/run` in a user's checkout once deleted the user's .venv (`rm -rf .venv`). Run on
    a copy with every tool it calls stubbed (each logs its arguments), the checkout's .venv stays
    whole, and CI's venv is made, activated and used inside .ci-tmp."""
    checkout, tools, log = tmp_path / "checkout", tmp_path / "tools", tmp_path / "calls.log"
    (checkout / ".ci").mkdir(parents=True)
    (checkout / ".ci" / "run").write_text((REPOSITORY / ".ci" / "run").read_text())
    (checkout / ".venv" / "bin").mkdir(parents=True)
    (checkout / ".venv" / "bin" / "activate").write_text("echo 'the checkout venv was activated' >&2; exit 9\n")
    tools.mkdir()
    stub = '#!/bin/sh\necho "$(basename "$0") $*" >> "$CALLS"\n'
    for tool in ("cmake", "valgrind", "ffmpeg", "apt-get", "pip", "orchestrate", "ruff", "python"):
        (tools / tool).write_text(stub)
    activate = 'echo "echo activated $3 >> \\"$CALLS\\"" > "$3/bin/activate"'
    (tools / "python3").write_text(f'{stub}mkdir -p "$3/bin" && {activate}\n')
    for tool in tools.iterdir():
        tool.chmod(0o755)
    result = subprocess.run(["bash", str(checkout / ".ci" / "run")], capture_output=True, text=True,
                            env={"PATH": f"{tools}:/usr/bin:/bin", "CALLS": str(log)})
    assert result.returncode == 0, result.stderr
    assert (checkout / ".venv" / "bin" / "activate").read_text().startswith("echo 'the checkout venv")
    venv = checkout / ".ci-tmp" / "venv"
    assert log.read_text().splitlines() == [
        f"python3 -m venv {venv}", f"activated {venv}", 'pip install -q -e .[test]', "orchestrate build",
        "ruff check .", "python -m pytest -q"]
