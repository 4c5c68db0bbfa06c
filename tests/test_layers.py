"""The import direction of DESIGN.md, as a test: a lower layer never imports a higher one."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "oma"

# layer of each subpackage; a module may import only from layers <= its own
# (same-layer siblings are disallowed except inside the same subpackage)
LAYERS = {"_validation": 0, "_optional": 0, "_numba": 0, "_stats": 0, "_gunzip": 0,
          "_threads": 0, "core": 1, "io": 2, "signal": 2,
          "modal": 2, "identify": 3, "sim": 3, "damping": 3.5, "scenario": 3.8, "compare": 4,
          "plot": 5, "html_report": 5.5, "campaign": 6, "monitor": 6,
          "_output": 0, "cli": 7}


def _subpackage(path: Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0].removesuffix(".py") if len(rel.parts) > 1 or rel.name != "__init__.py" else ""


def _imported_subpackages(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg_parts = path.relative_to(ROOT.parent).with_suffix("").parts
    if path.name == "__init__.py":
        pkg_parts = pkg_parts[:-1]
        base = list(pkg_parts)
    else:
        base = list(pkg_parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base[: len(base) - (node.level - 1)] + (node.module.split(".") if node.module else [])
                if not node.module:
                    parts = parts + [a.name for a in node.names]
            else:
                parts = (node.module or "").split(".")
            if parts and parts[0] == "oma" and len(parts) > 1:
                yield parts[1], node.lineno
            elif parts == ["oma"]:
                for a in node.names:
                    yield a.name, node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "oma" and len(parts) > 1:
                    yield parts[1], node.lineno


MODULES = sorted(p for p in ROOT.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_follow_layers(path):
    own = _subpackage(path)
    if own not in LAYERS:
        return  # oma/__init__.py re-exports nouns from core
    for target, line in _imported_subpackages(path):
        if target == own or target not in LAYERS:
            continue
        assert LAYERS[target] < LAYERS[own], (
            f"{path.relative_to(ROOT)}:{line} imports oma.{target} (layer {LAYERS[target]}) "
            f"from oma.{own} (layer {LAYERS[own]}); see DESIGN.md 'Direction of imports'")
