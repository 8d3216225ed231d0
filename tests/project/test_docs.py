"""The docs stand alone: generated tables equal the FMUs' model descriptions, every path resolves."""

from __future__ import annotations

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
