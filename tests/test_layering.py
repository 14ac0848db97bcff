"""The layering rule of docs/ARCHITECTURE.md, read off the source: a module imports only from its own
layer or the layers below it, and no module imports another module's private names.

Every ``import``/``from ... import`` counts, at module top or inside a function; only imports under
``if TYPE_CHECKING:`` (type hints, never run) are exempt. The checker reads the files as text (ast),
so it sees the graph as written, not what one import order happens to execute.

Imports sit at the module top (issue 24): inside a function only an optional dependency (a module
of an extra, :data:`softjet_env.extras.EXTRA_OF`, or a package module that imports one at its top)
or an import whose line says why it must wait, ``# lazy: <why>`` (an import cycle, an optional
dependency imported by a core package's submodule).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import softjet_env
from softjet_env.extras import EXTRA_OF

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


def _planted_package(tmp_path: Path, source: str, siblings: dict[str, str] | None = None) -> Path:
    """A throw-away softjet_env package whose physics/planted.py holds ``source`` (beside ``siblings``)."""
    pkg = tmp_path / "softjet_env"
    (pkg / "physics").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "physics" / "__init__.py").write_text("")
    for name, text in (siblings or {}).items():
        (pkg / "physics" / name).write_text(text)
    (pkg / "physics" / "planted.py").write_text(source)
    return pkg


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
    pkg = _planted_package(tmp_path, source)
    (pkg / "physics" / "hinted.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..envs.core import EnvCore\n")
    found = violations(pkg)
    assert len(found) == 1 and expected in found[0], found
    assert found[0].startswith("softjet_env.physics.planted:")


#: The mark that lets a function-level import of a core module stay: ``# lazy: <why>``.
LAZY_MARK = "# lazy:"


def _module_name(path: Path, root: Path) -> list[str]:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _targets(node: ast.Import | ast.ImportFrom, here: list[str]) -> list[str]:
    """Dotted names an import statement may load (``from a import b``: ``a`` and ``a.b``)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = here[: len(here) - (node.level - 1)] if node.level else []
    mod = base + (node.module.split(".") if node.module else [])
    return [".".join(mod)] + [".".join(mod + [a.name]) for a in node.names]


def optional_modules(package_dir: Path, optional=frozenset(EXTRA_OF)) -> set[str]:
    """The optional top-level packages plus every module of the package that imports one at its
    top (unguarded, directly or through another such module): importing those needs the extra."""
    root = package_dir.parent
    tops: dict[str, set[str]] = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = _module_name(path, root)
        here = parts if path.name == "__init__.py" else parts[:-1]
        body = ast.parse(path.read_text(encoding="utf-8")).body
        tops[".".join(parts)] = {t for node in body if isinstance(node, (ast.Import, ast.ImportFrom))
                                 for t in _targets(node, here)}
    found = set(optional)
    while True:
        more = {m for m, ts in tops.items() if m not in found and any(t.split(".")[0] in found or t in found
                                                                       for t in ts)}
        if not more:
            return found
        found |= more


def function_level_imports(package_dir: Path, optional=frozenset(EXTRA_OF)) -> list[str]:
    """``file:line: imports MODULE inside FUNCTION()...`` for each import in a function body that
    loads a core module (not in :func:`optional_modules`) without a ``# lazy: <why>`` mark."""
    root = package_dir.parent
    allowed = optional_modules(package_dir, optional)
    found = []
    for path in sorted(package_dir.rglob("*.py")):
        parts = _module_name(path, root)
        here = parts if path.name == "__init__.py" else parts[:-1]
        source = path.read_text(encoding="utf-8")
        lines = source.splitlines()
        for node, function in _imports_in_functions(ast.parse(source)):
            text = " ".join(lines[node.lineno - 1:node.end_lineno])
            if LAZY_MARK in text and text.split(LAZY_MARK, 1)[1].strip():
                continue
            targets = _targets(node, here)
            if any(t.split(".")[0] in allowed or t in allowed for t in targets):
                continue
            found.append(f"{path.relative_to(root).as_posix()}:{node.lineno}: imports {targets[0]} inside"
                         f" {function}(): move it to the module top, or say why it must wait"
                         f" ('{LAZY_MARK} <why>'); optional dependencies: {', '.join(sorted(optional))}")
    return found


def _imports_in_functions(node: ast.AST, function: str | None = None):
    """Yield (import statement, name of the innermost function around it) below ``node``."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield from _imports_in_functions(child, child.name)
        elif isinstance(child, (ast.Import, ast.ImportFrom)) and function is not None:
            yield child, function
        else:
            yield from _imports_in_functions(child, function)


def test_imports_sit_at_the_module_top_except_optional_dependencies():
    assert function_level_imports(Path(softjet_env.__file__).parent) == []


@pytest.mark.parametrize(("source", "flagged"), [
    ("def f():\n    import numpy as np\n", "planted.py:2: imports numpy inside f()"),
    ("def f():\n    from ..errors import ParameterError\n", "planted.py:2: imports softjet_env.errors inside f()"),
    ("class C:\n    def m(self):\n        from scipy import optimize\n", "planted.py:3: imports scipy inside m()"),
    ("def f():\n    def g():\n        import json\n", "planted.py:3: imports json inside g()"),
    ("def f():\n    from . import geometry  # lazy:\n", "planted.py:2: imports softjet_env.physics inside f()"),
    ("def f():\n    import matplotlib.pyplot as plt\n", None),
    ("def f():\n    from .uses_torch import model\n", None),  # a module that imports an optional one
    ("def f():\n    from .geometry import area  # lazy: an import cycle\n", None),
    ("import numpy as np\n\n\ndef f():\n    return np.pi\n", None),
])
def test_the_checker_catches_a_planted_function_level_import(tmp_path, source, flagged):
    pkg = _planted_package(tmp_path, source, {"geometry.py": "area = 1.0\n",
                                              "uses_torch.py": "import torch\n\nmodel = torch.nn\n"})
    found = function_level_imports(pkg, optional=frozenset({"torch", "matplotlib"}))
    if flagged is None:
        assert found == []
    else:
        assert len(found) == 1 and found[0].startswith("softjet_env/physics/" + flagged), found
