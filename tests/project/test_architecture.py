"""The package's shape: the layers contract (import-linter), module size, no repeated logic.

The layers are written down once, in pyproject.toml's ``[tool.importlinter]`` contract, and
drawn in docs/architecture.md.
"""

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "wl_drake"
MAX_MODULE_LINES = 400
"""A module longer than this holds more than one concept (STYLE.md, guideline 1)."""


def _lint_imports(cwd: Path, extra_path: Path | None = None) -> subprocess.CompletedProcess:
    env = None if extra_path is None else {**os.environ, "PYTHONPATH": str(extra_path)}
    exe = Path(sys.executable).with_name("lint-imports")
    return subprocess.run(
        [str(exe), "--config", str(cwd / "pyproject.toml"), "--no-cache"],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )


def test_layers_contract_is_kept():
    r = _lint_imports(ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 kept, 0 broken" in r.stdout


@pytest.mark.parametrize("lower, upper", [("model", "cli"), ("control", "plants"), ("planning", "sim")])
def test_a_planted_upward_import_breaks_the_contract(tmp_path, lower, upper):
    """The contract is not vacuous: an import of a higher (or sibling) layer from a lower one fails it."""
    shutil.copytree(PACKAGE, tmp_path / "wl_drake", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "wl_drake" / lower / "planted.py").write_text(f"import wl_drake.{upper}  # noqa: F401\n")
    r = _lint_imports(tmp_path, extra_path=tmp_path)
    assert r.returncode != 0
    assert f"wl_drake.{lower}.planted -> wl_drake.{upper}" in r.stdout, r.stdout


def test_layers_cover_every_subpackage():
    contract = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]
    named = {name.strip() for layer in contract["layers"] for name in layer.split("|")}
    present = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    present |= {p.stem for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__")}
    assert present == named


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_is_too_long(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f"{path.relative_to(ROOT)}: {lines} lines"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_are_at_module_top(path):
    """Imports inside functions hide a module's dependencies (and an import cycle); a deferred
    import is allowed only with a comment on its line or the line above saying why
    (``# Deferred: ...``)."""
    source = path.read_text()
    lines = source.splitlines()
    tree = ast.parse(source)
    inner = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    said = " ".join(lines[max(sub.lineno - 2, 0) : sub.lineno]).lower()
                    if "# deferred:" not in said:
                        inner.append(sub.lineno)
    assert not inner, f"{path.relative_to(ROOT)}: imports inside functions at lines {inner}"


@pytest.mark.slow  # pylint over the package: 12 s of CPU (--cpu-durations, 2026-12-23)
def test_no_repeated_logic():
    """pylint's duplicate-code check over the package (imports, docstrings and comments aside)."""
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pylint",
            "--disable=all",
            "--enable=duplicate-code",
            "--min-similarity-lines=6",
            "--ignore-imports=yes",
            "--ignore-docstrings=yes",
            "--ignore-comments=yes",
            "--score=no",
            str(PACKAGE),
        ],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert r.returncode == 0, r.stdout


def _layer_of() -> dict[str, int]:
    """Subpackage (or bottom module) -> its layer's rank, 0 the highest (the contract's order)."""
    contract = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]
    return {name.strip(): rank for rank, layer in enumerate(contract["layers"]) for name in layer.split("|")}


def _lazy_targets(path: Path) -> list[str]:
    """The modules a package's ``lazy_exports`` table names: its exports' modules (the keys) and its
    computed names' modules (``computed={name: (module, function)}``)."""
    targets = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "lazy_exports":
            exports = node.args[1]
            computed = node.args[2:] + [k.value for k in node.keywords if k.arg == "computed"]
            targets += [ast.literal_eval(k) for k in exports.keys]
            targets += [ast.literal_eval(v)[0] for table in computed for v in table.values]
    return targets


def _upward(package: str, target: str, rank: dict[str, int]) -> bool:
    """Whether ``package`` (``wl_drake.X...``) naming ``target`` reaches up or sideways in the layers."""
    own, other = package.split(".")[1], target.split(".")[1]
    return own != other and rank[other] <= rank[own]


def test_lazy_re_exports_keep_the_layers():
    """A lazily re-exported name is an import that import-linter cannot see (the module is a string):
    each package's table may name only its own modules and those of lower layers."""
    rank = _layer_of()
    assert _upward("wl_drake.model", "wl_drake.cli.parser", rank)  # the check is not vacuous
    assert _upward("wl_drake.control", "wl_drake.plants.kinematic", rank)  # siblings stay independent
    wrong, named = [], 0
    for path in sorted(PACKAGE.rglob("__init__.py")):
        if path.parent == PACKAGE:
            continue  # wl_drake/__init__.py: the user-level API from every layer; no module imports it
        package = ".".join(path.parent.relative_to(ROOT).parts)
        targets = _lazy_targets(path)
        named += len(targets)
        wrong += [f"{package} -> {t}" for t in targets if _upward(package, t, rank)]
    assert named > 20, "the lazy export tables were not found"
    assert not wrong, "\n".join(wrong)
