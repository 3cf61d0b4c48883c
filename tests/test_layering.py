"""Package layering (issue 10): utilities at the top level, the command line in its own package.

Read from the source (``ast``), not by importing, so a lazy import inside a function counts too:
- nothing under ``stariss_jax.sim`` imports ``stariss_jax.analysis`` or ``stariss_jax.cli``;
- ``stariss_jax.structures`` imports neither ``sim`` nor ``cli``; ``stariss_jax.multibody`` (the core) imports none of ``sim``, ``analysis``, ``cli``;
- the top-level utilities (``units``, ``outputs``, ``params_spec``) import no other stariss_jax module.
"""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "stariss_jax"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return {m for m in out if m.startswith("stariss_jax")}


def _offenders(subpackage: str, forbidden: tuple[str, ...]) -> list[str]:
    bad = []
    for path in sorted((PKG / subpackage).rglob("*.py")):
        for mod in _imports(path):
            if any(mod == f or mod.startswith(f + ".") for f in forbidden):
                bad.append(f"{path.relative_to(PKG.parent)} imports {mod}")
    return bad


@pytest.mark.parametrize(
    "subpackage, forbidden",
    [
        ("sim", ("stariss_jax.analysis", "stariss_jax.cli")),
        ("structures", ("stariss_jax.sim", "stariss_jax.cli")),
        ("bodies", ("stariss_jax.sim", "stariss_jax.analysis", "stariss_jax.cli")),
        ("multibody", ("stariss_jax.sim", "stariss_jax.analysis", "stariss_jax.cli")),
    ],
)
def test_subpackage_does_not_import_upward(subpackage, forbidden):
    assert _offenders(subpackage, forbidden) == []


@pytest.mark.parametrize("module", ["units.py", "outputs.py", "params_spec.py"])
def test_top_level_utilities_are_leaves(module):
    assert _imports(PKG / module) == set()


def test_command_line_is_its_own_package():
    assert (PKG / "cli" / "__init__.py").is_file()
    assert not (PKG / "sim" / "cli_sim.py").exists()
    assert not (PKG / "structures" / "cli_modes.py").exists()


def _formulation_name_comparisons(path: Path, tree: ast.AST, names: set[str]) -> list[str]:
    """``x == "NAME"`` / ``x != "NAME"`` / ``x in ("NAME", ...)`` with NAME a registered formulation, in ``tree``
    (the parsed ``path``)."""

    def literals(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return [node.value]
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            return [e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
        return []

    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            hit = {s for n in [node.left, *node.comparators] for s in literals(n)} & names
            if hit:
                bad.append(f"{path.relative_to(PKG.parent)}:{node.lineno} compares with {sorted(hit)}")
    return bad


def test_no_code_branches_on_a_formulation_name():
    """Issue 10: a new formulation is data plus one module. The generic machinery (everything but the
    one-formulation design studies of ``analysis/studies/``, which may serve one formulation only) never compares
    with a formulation's name: what differs is a hook of the formulation's registration
    (``stariss_jax/sim/formulations.py``: ``configure``, ``times``, ``write``, ``overrides``, ``sweep``, ...)."""
    trees = {path: ast.parse(path.read_text()) for path in sorted(PKG.rglob("*.py"))}
    names = set()  # the registered names, read from the Formulation(name="...") calls (nothing imported)
    for tree in trees.values():
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Formulation":
                names |= {k.value.value for k in node.keywords if k.arg == "name" and isinstance(k.value, ast.Constant)}
    assert {"phase1", "phase2", "phase3"} <= names
    bad = []
    for path, tree in trees.items():
        if (PKG / "analysis" / "studies") not in path.parents:
            bad += _formulation_name_comparisons(path, tree, names)
    assert bad == []
