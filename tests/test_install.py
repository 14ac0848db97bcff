"""The installed package (issue 9): the wheel holds every file the library reads at run time.

``test_wheel_ships_every_source_file`` builds the wheel from the checkout's tracked files into
``tmp_path`` and checks that each tracked file under assets/ and train/configs/ and each .py under
softjet_env/ is in it, byte for byte, at the place softjet_env/resources.py looks for it. When
``make test`` runs the suite (SOFTJET_TEST_INSTALLED=1) it checks the wheel ``make`` has just built
and installed (build/wheel, from a cleaned build folder) instead of building a second one, unless a
source file is newer than that wheel.
``test_suite_runs_on_the_installed_package`` checks, when ``make test`` runs the suite
(SOFTJET_TEST_INSTALLED=1), that the tests import the installed wheel and not the checkout, so a
file missing from the wheel cannot be hidden by the checkout's copy.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import softjet_env
from softjet_env import resources

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(softjet_env.__file__).resolve().parent
#: repository folder -> where the wheel puts its files (pyproject.toml's package-dir mapping)
MAPPED = {
    "assets": "softjet_env/assets",
    "train/configs": "softjet_env/assets/configs",
}
#: What the build reads besides the mapped folders and the package's sources.
BUILD_FILES = ("pyproject.toml", "README.md")


def _tracked_files() -> list[str]:
    """Repository-relative paths of the files the wheel must ship (tracked by git when possible)."""
    folders = [*MAPPED, "softjet_env"]
    if (ROOT / ".git").exists() and shutil.which("git"):
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--", *folders],
                             capture_output=True, check=True).stdout.decode()
        # git lists a file deleted in the work tree until the deletion is staged
        files = [f for f in out.split("\0") if f and (ROOT / f).is_file()]
    else:
        files = [p.relative_to(ROOT).as_posix() for d in folders for p in (ROOT / d).rglob("*")
                 if p.is_file() and "__pycache__" not in p.parts]
    return [f for f in files if not f.startswith("softjet_env/") or f.endswith(".py")]


def _wheel_name(repo_path: str) -> str:
    for folder, target in MAPPED.items():
        if repo_path.startswith(folder + "/"):
            return target + repo_path[len(folder):]
    return repo_path


def _installed_wheel(files: list[str]) -> Path | None:
    """The wheel ``make test`` built and installed (the Makefile's WHEEL_DIR, build/wheel) when the
    suite runs on it and no file the wheel is made from is newer; else None."""
    if os.environ.get("SOFTJET_TEST_INSTALLED") != "1":
        return None
    wheels = list((ROOT / "build" / "wheel").glob("softjet_env-*.whl"))
    if len(wheels) != 1:
        return None
    newest_source = max((ROOT / f).stat().st_mtime for f in (*files, *BUILD_FILES))
    return wheels[0] if wheels[0].stat().st_mtime >= newest_source else None


@pytest.mark.skipif(not all((ROOT / d).is_dir() for d in (*MAPPED, "softjet_env"))
                    or not (ROOT / "pyproject.toml").is_file(),
                    reason="needs the source checkout (assets/, train/configs/, pyproject.toml)")
def test_wheel_ships_every_source_file(tmp_path):
    files = _tracked_files()
    assert any(f.startswith("assets/prototypes/") for f in files), files
    assert any(f.startswith("assets/policies/") for f in files), files
    assert any(f.startswith("train/configs/") for f in files), files
    wheel = installed = _installed_wheel(files)
    if wheel is None:
        # Build from a copy of exactly these files: no stale build/ folder of the checkout can add a
        # file, and nothing is written into the repository.
        src = tmp_path / "src"
        for f in (*files, *BUILD_FILES):
            (src / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / f, src / f)
        proc = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q",
                               "-w", str(tmp_path / "dist")], capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        (wheel,) = (tmp_path / "dist").glob("softjet_env-*.whl")
        # The backend builds out of tree: nothing is left in the sources (setuptools left build/ and
        # softjet_env.egg-info in the checkout on every `pip install .`).
        assert sorted(p.name for p in src.iterdir()) == sorted({f.split("/")[0] for f in (*files, *BUILD_FILES)})
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        missing = [f for f in files if _wheel_name(f) not in names]
        assert not missing, f"missing from the wheel: {missing}"
        different = [f for f in files if zf.read(_wheel_name(f)) != (ROOT / f).read_bytes()]
        assert not different, f"differ from the sources: {different}"
        if installed is not None:  # and it is the wheel the suite runs on
            modules = [n for n in names if n.startswith("softjet_env/") and n.endswith(".py")]
            changed = [n for n in modules if zf.read(n) != (PACKAGE.parent / n).read_bytes()]
            assert modules and not changed, f"the installed package differs from {wheel.name}: {changed}"
    top = {n.split("/")[0] for n in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"softjet_env"}, top
    assert not [n for n in names if n.endswith((".pyc", ".pyo")) or "__pycache__" in n]
    # one package (an __init__.py) for every folder of the sources that holds modules
    packages = {Path(f).parent.as_posix() for f in files if f.startswith("softjet_env/") and f.endswith(".py")}
    assert {"softjet_env/physics", "softjet_env/sim", "softjet_env/envs", "softjet_env/cli"} <= packages
    assert not [p for p in packages if f"{p}/__init__.py" not in names]


@pytest.mark.skipif(os.environ.get("SOFTJET_TEST_INSTALLED") != "1",
                    reason="only when `make test` runs the suite on the installed wheel")
def test_suite_runs_on_the_installed_package():
    # (the venv may live inside the checkout, as .venv does: compare with the checkout's package)
    assert PACKAGE != ROOT / "softjet_env", f"tests imported the checkout's package {PACKAGE}, not the wheel"
    assert "site-packages" in PACKAGE.parts, PACKAGE
    # The tests' optional imports (importorskip) must not skip in CI: `make test` installs every
    # extra they need, so each import here must succeed.
    import importlib
    for module in ("stable_baselines3", "yaml", "ray", "pyarrow", "onnx", "onnxruntime", "cma", "hypothesis",
                   "matplotlib", "imageio", "moviepy"):
        importlib.import_module(module)
    for kind in ("prototype", "policy", "config"):
        d = resources.resource_dir(kind)
        assert d is not None and PACKAGE in d.parents, (kind, d)
    # every shipped file of the checkout is found by name in the installed package
    for kind, folder in (("prototype", "assets/prototypes"), ("policy", "assets/policies"),
                         ("config", "train/configs")):
        suffixes = {"prototype": (".toml",), "policy": (".zip",), "config": (".yaml", ".yml")}[kind]
        names = sorted(p.stem for p in (ROOT / folder).iterdir() if p.suffix in suffixes)
        assert names and resources.available(kind) == names, (kind, names)
        for name in names:
            assert PACKAGE in resources.resolve(kind, name).resolve().parents
