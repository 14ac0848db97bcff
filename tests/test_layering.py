"""The layering rule of docs/ARCHITECTURE.md, read off the source: a module imports only from its own
layer or the layers below it, and no module imports another module's private names.

Every ``import``/``from ... import`` counts, at module top or inside a function; only imports under
``if TYPE_CHECKING:`` (type hints, never run) are exempt. The checker reads the files as text (ast),
so it sees the graph as written, not what one import order happens to execute.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import softjet_env

#: Layer of each top-level module or subpackage of softjet_env, lowest first (docs/ARCHITECTURE.md).
LAYERS = {
    "errors": 0, "limits": 0, "resources": 0, "atomic_files": 0, "compiled": 0, "extras": 0,
    "physics": 1,
    "prototypes": 2,
    "sim": 3,
    "realism": 4,
    "envs": 5,
    "paper": 6, "rl": 6, "viz": 6, "fitting": 6, "verification": 6, "identification": 6,
    "cli": 7,
    "__init__": 8, "__main__": 8,  # the public API and `python -m softjet_env`, above everything
}


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes inside ``if TYPE_CHECKING:`` blocks."""
    inside: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                for child in node.body:
                    inside.update(id(n) for n in ast.walk(child))
    return inside


def imports_of(package_dir: Path, package: str = "softjet_env"):
    """Yield (module, line, imported module, imported names) for every import inside ``package``."""
    root = package_dir.parent
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        here = parts[:-1]  # the package the module sits in
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_checking_nodes(tree)
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[: len(here) - (node.level - 1)]
                    target = base + (node.module.split(".") if node.module else [])
                else:
                    target = (node.module or "").split(".")
                names = [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == package:
                        yield ".".join(parts), node.lineno, alias.name.split("."), []
                continue
            else:
                continue
            if target and target[0] == package:
                yield ".".join(parts), node.lineno, target, names


def layer_of(module_parts: list[str]) -> str:
    """The LAYERS key of a module given as its dotted parts (``softjet_env.sim.single``)."""
    return module_parts[1] if len(module_parts) > 1 else "__init__"


def violations(package_dir: Path, package: str = "softjet_env") -> list[str]:
    found = []
    for module, line, target, names in imports_of(package_dir, package):
        mine = layer_of(module.split("."))
        # ``from softjet_env import x`` imports the top-level names (a subpackage or module each)
        targets = [names_part for names_part in names] if len(target) == 1 else [target[1]]
        for t in targets:
            if t in LAYERS and mine in LAYERS and LAYERS[t] > LAYERS[mine]:
                found.append(f"{module}:{line}: layer {mine!r} imports {'.'.join(target + ([t] if len(target) == 1 else []))}"
                             f" of the higher layer {t!r}")
        for n in names:
            if n.startswith("_") and not n.startswith("__"):
                found.append(f"{module}:{line}: imports the private name {n} of {'.'.join(target)}")
    return found


def test_every_module_of_the_package_has_a_layer():
    package_dir = Path(softjet_env.__file__).parent
    tops = {p.stem if p.is_file() else p.name for p in package_dir.iterdir()
            if (p.suffix == ".py" or (p / "__init__.py").is_file())}
    tops.discard("assets")  # data, mapped into the wheel (pyproject.toml)
    assert tops <= set(LAYERS), f"modules without a layer in this test: {sorted(tops - set(LAYERS))}"


def test_no_module_imports_a_higher_layer_or_a_private_name():
    assert violations(Path(softjet_env.__file__).parent) == []


@pytest.mark.parametrize(("source", "expected"), [
    ("from ..envs.core import EnvCore\n", "layer 'physics' imports softjet_env.envs.core of the higher layer 'envs'"),
    ("def f():\n    from ..prototypes import load_prototype\n", "layer 'physics' imports softjet_env.prototypes"),
    ("import softjet_env.sim.single\n", "layer 'physics' imports softjet_env.sim.single of the higher layer 'sim'"),
    ("from .. import cli\n", "layer 'physics' imports softjet_env.cli of the higher layer 'cli'"),
    ("from .geometry import _private\n", "imports the private name _private of softjet_env.physics.geometry"),
])
def test_the_checker_catches_a_planted_upward_import(tmp_path, source, expected):
    pkg = tmp_path / "softjet_env"
    (pkg / "physics").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "physics" / "__init__.py").write_text("")
    (pkg / "physics" / "planted.py").write_text(source)
    (pkg / "physics" / "hinted.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..envs.core import EnvCore\n")
    found = violations(pkg)
    assert len(found) == 1 and expected in found[0], found
    assert found[0].startswith("softjet_env.physics.planted:")
