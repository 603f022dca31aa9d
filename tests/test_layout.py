"""The package's shape: short modules, one definition of each shared concept.

The import direction itself is checked by import-linter (``.importlinter``, run by
``make test``); these tests scan the package's syntax trees for what import-linter
cannot see: modules past 500 lines, and twins (a concept implemented twice, which then
drifts: two HAC covariances with different bandwidth rules, two ``STATE_INPUTS`` with
different contents, ...).
"""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "rollpipe"
MODULES = sorted(PACKAGE.rglob("*.py"))
MAX_LINES = 500


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _trees() -> dict[str, ast.Module]:
    return {_rel(p): ast.parse(p.read_text(encoding="utf-8"), _rel(p)) for p in MODULES}


TREES = _trees()


def _definitions() -> dict[str, list[str]]:
    """Every function, class and module-level name binding: name -> where defined."""
    found: dict[str, list[str]] = defaultdict(list)
    for rel, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                found[node.name].append(f"{rel}:{node.lineno}")
        for node in tree.body:  # module-level constants
            targets = node.targets if isinstance(node, ast.Assign) else []
            if isinstance(node, ast.AnnAssign):
                targets = [node.target]
            for t in targets:
                if isinstance(t, ast.Name):
                    found[t.id].append(f"{rel}:{node.lineno}")
    return found


DEFS = _definitions()


def test_the_scan_sees_the_package():
    # guards the scan itself: a broken walk would make every twin test pass vacuously
    assert len(TREES) > 50
    assert DEFS["FuzzyModel"] and DEFS["simulate_ftr"] and DEFS["hac_covariance"]


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_no_module_over_500_lines(path: Path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{_rel(path)}: {n} lines (split it by concept)"


#: concepts that once had twins, by the name (pattern) of their one definition
ONE_DEFINITION = {
    "HAC covariance": r"^_?hac_covariance$",
    "coefficient of determination": r"^_?r2(_score)?$",
    "rig state inputs": r"^STATE_INPUTS$",
    "not-fitted error": r"^NotFittedError$",
    "roll angle from sideslip": r"^_?(roll_from_sideslip|phi_from|phi)$",
    "plain-Python converter": r"^_?(plain|jsonable|to_plain)$",
    "local membership cell widths": r"^_?(local_widths|local_cell_widths)$",
    "option field": r"^option$",
}


@pytest.mark.parametrize("concept", sorted(ONE_DEFINITION))
def test_one_definition(concept: str):
    pattern = re.compile(ONE_DEFINITION[concept])
    where = [loc for name, locs in DEFS.items() if pattern.match(name) for loc in locs]
    assert len(where) == 1, f"{concept} defined {len(where)} times: {where}"


def _calls(attr: str) -> list[str]:
    out = []
    for rel, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                if node.func.attr == attr:
                    out.append(f"{rel}:{node.lineno}")
    return out


def test_time_blocks_cut_in_one_place():
    where = [w for w in _calls("array_split") if not w.startswith("rollpipe/models/blocks.py")]
    assert not where, f"time blocks cut outside models/blocks.py: {where}"


def test_numpy_to_plain_in_one_place():
    """Only rollpipe/plain.py turns NumPy scalars into Python ones for JSON/YAML."""
    where = []
    for rel, tree in TREES.items():
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id == "isinstance"
                and len(node.args) == 2
                and "generic" in ast.unparse(node.args[1])
            ):
                where.append(f"{rel}:{node.lineno}")
    assert all(w.startswith("rollpipe/plain.py") for w in where), where


def test_no_theta_rad_fallback():
    """Ingest always writes theta_rad: nobody substitutes a default for a missing one
    (``x if "theta_rad" in frame.columns else y``; refusing a missing one is fine)."""
    where = []
    for rel, tree in TREES.items():
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Compare)
                and isinstance(node.left, ast.Constant)
                and node.left.value == "theta_rad"
                and any(isinstance(op, ast.In) for op in node.ops)
            ):
                where.append(f"{rel}:{node.lineno}")
    assert not where, f"theta_rad fallback at {where}"


def test_arcsin_only_in_kinematics():
    """Angles from sines (beta from phi, phi from beta) are the kinematics module's."""
    where = [w for w in _calls("arcsin") if not w.startswith("rollpipe/physics/kinematics.py")]
    assert not where, where


def test_tests_import_the_package_normally():
    offenders = [
        _rel(p)
        for p in (ROOT / "tests").rglob("*.py")
        if p.name != "test_layout.py" and "sys.path.insert" in p.read_text(encoding="utf-8")
    ]
    assert not offenders, offenders
