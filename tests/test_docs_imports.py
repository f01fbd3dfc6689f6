"""Every ``from morphq... import name`` in a Python block of the docs and the README names a
module that exists and a name it defines: a moved name leaves no stale example behind (found:
docs/aero.md imported ``AeroConfig`` from a module that does not define it)."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)


def _imports() -> list[tuple[str, str, str]]:
    """(file, module, name) of every morphq import in the Python blocks."""
    found = []
    for path in sorted([*ROOT.glob("docs/*.md"), ROOT / "README.md"]):
        for block in BLOCK.findall(path.read_text()):
            try:
                tree = ast.parse(block)
            except SyntaxError:  # a session transcript or a fragment: its import lines alone
                lines = [ln for ln in block.splitlines() if ln.startswith(("from ", "import "))]
                tree = ast.parse("\n".join(lines))
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("morphq"):
                    found += [(path.name, node.module or "", a.name) for a in node.names]
    return found


def test_the_docs_import_what_exists() -> None:
    found = _imports()
    assert len(found) > 20  # the scan reads the blocks
    bad = []
    for where, module, name in found:
        try:
            mod = importlib.import_module(module)
        except ImportError as exc:
            bad.append(f"{where}: {module} ({exc})")
            continue
        if not hasattr(mod, name):
            try:
                importlib.import_module(f"{module}.{name}")
            except ImportError:
                bad.append(f"{where}: {module} has no {name}")
    assert not bad, "\n".join(bad)
