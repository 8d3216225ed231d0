"""The package as a user gets it: the wheel and the sdist, built with ``python -m build``, pass
``twine check``; installed into a fresh virtual environment, each builds the FMUs, runs the
paper's example and trains the DQN from an empty folder, with no checkout in sight.

The fresh environment sees this one's site-packages through a .pth file, so pip resolves the
package's requirements (its ``rl`` extra too) against what is installed here and installs only
the package itself: its files and its declared requirements are checked in seconds, without
installing the wheels of its dependencies again.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

from nacpg_cosim.components import build

pytestmark = [pytest.mark.packaging, pytest.mark.integration]

ROOT = Path(__file__).resolve().parents[2]


def run(command: list[str], cwd: Path | None = None, env: dict[str, str] | None = None) -> str:
    result = subprocess.run([str(part) for part in command], cwd=cwd, env=env, capture_output=True, text=True)
    assert result.returncode == 0, f"{command} failed:\n{result.stdout}\n{result.stderr}"
    return result.stdout


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> dict[str, Path]:
    """The wheel and the sdist of the checkout, by kind."""
    out = tmp_path_factory.mktemp("dist")
    run([sys.executable, "-m", "build", "--outdir", out, ROOT])
    (wheel,), (sdist,) = out.glob("*.whl"), out.glob("*.tar.gz")
    return {"wheel": wheel, "sdist": sdist}


def test_the_metadata_passes_twine_check(dist):
    run([sys.executable, "-m", "twine", "check", "--strict", *dist.values()])


def test_the_wheel_holds_every_source_once_and_the_models_as_packages(dist):
    with zipfile.ZipFile(dist["wheel"]) as wheel:
        files = {name: wheel.read(name) for name in wheel.namelist() if name.startswith("nacpg_cosim/")}
    tracked = run(["git", "ls-files", "components", "orchestration", "rl", "scenarios"], ROOT).split()
    shipped = [path for path in tracked if not path.endswith(".md") or path.endswith("embedded/README.md")]
    copies = {path: [name for name, data in files.items() if Path(name).name == Path(path).name
                     and data == (ROOT / path).read_bytes()] for path in shipped}
    assert {path: found for path, found in copies.items() if len(found) != 1} == {}  # each exactly once
    assert len(files) == len(shipped)  # and nothing else
    assert copies["components/nacpg_fmu/nacpg/model.py"] == ["nacpg_cosim/nacpg/model.py"]
    assert copies["components/fish_fmu/fish/kernel.c"] == ["nacpg_cosim/fish/kernel.c"]
    assert copies["components/fmu_support/__init__.py"] == ["nacpg_cosim/components/fmu_support/__init__.py"]
    assert copies["scenarios/paper-initial-gait.yaml"] == ["nacpg_cosim/scenarios/paper-initial-gait.yaml"]


@pytest.mark.parametrize("kind", ["wheel", "sdist"])
def test_the_installed_package_builds_runs_and_trains_from_an_empty_folder(kind, dist, tmp_path):
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv])
    scripts = venv / "bin"
    python = scripts / "python"
    site = Path(run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).strip())
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    # pip caches the wheel it builds from a local sdist under the sdist's path, which is the same
    # in every CI run: without --no-cache-dir an earlier run's wheel would be installed instead.
    run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-cache-dir",
         f"nacpg-cosim[rl] @ {dist[kind].as_uri()}"])

    here = tmp_path / "empty"
    here.mkdir()
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    env.update(XDG_CACHE_HOME=str(tmp_path / "cache"), MPLBACKEND="Agg")
    found = json.loads(run([python, "-c", "import json; from nacpg_cosim.components import build; "
                                          "print(json.dumps([str(build.COMPONENTS_DIR), build.cache_dir().name]))"],
                           here, env))
    bundled_names = run([python, "-c", "import importlib.util as util; print([name for name in ('nacpg', 'fish', "
                                       "'fmu_support', 'orchestration', 'rl') if util.find_spec(name)])"], here, env)
    assert bundled_names.strip() == "[]"  # one package, nacpg_cosim: no installed module has an FMU's names
    assert Path(found[0]).is_relative_to(site)  # the installed sources, not the checkout's
    assert found[1] == build.cache_dir().name  # the same digests as the checkout's sources

    built = run([scripts / "orchestrate", "build"], here, env).split()  # into ./build/fmus, for other tools
    assert sorted(built) == sorted(str(Path("build") / "fmus" / f"{name}.fmu") for name in build.COMPONENTS)
    assert all((here / path).is_file() for path in built)
    assert run([scripts / "orchestrate", "example", "paper-initial-gait"], here, env).strip() == \
        str(Path("paper-initial-gait.yaml"))
    run([scripts / "orchestrate", "run", "paper-initial-gait.yaml"], here, env)  # builds into the cache
    cache = tmp_path / "cache" / "nacpg-cosim" / "fmus" / found[1]
    assert (cache / "NACPG.fmu").is_file() and (cache / "RoboticFish.fmu").is_file()
    summary = json.loads((here / "results" / "paper-initial-gait" / "summary.json").read_text())
    assert summary["metrics"]["fish"][0]["mean_speed"] == pytest.approx(0.30, rel=0.05)  # the initial gait
    assert "swim.gif" in summary["files"]  # the fish's plug-in, found through the wheel's entry point

    run([scripts / "cpg-rl", "train", "--episodes", "1"], here, env)
    assert (here / "results" / "dqn-seed0" / "best_parameters.json").is_file()
    version = run([scripts / "orchestrate", "--version"], here, env).split()
    assert version == ["orchestrate", metadata.version("nacpg-cosim")]
