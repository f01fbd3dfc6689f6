"""Files and functions a reader can hold (issue 8): no module over 400 lines, no function over 80.

A module's size is its number of physical lines (``wc -l``); a function's is the number of lines
of its body after the docstring, from the first statement to the last line (nested functions
and methods are counted on their own as well as in the function holding them). The limits are
the style guide's ("a module that outgrows about 400 lines splits by concept").

Run as a script to list the largest modules and longest functions of ``src/morphq``::

    python tests/test_sizes.py          # the 15 largest of each
    python tests/test_sizes.py --all    # every module and function over half the limit
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "morphq"

#: Lines a module may have.
MODULE_LIMIT = 400
#: Body lines (after the docstring) a function may have.
FUNCTION_LIMIT = 80

#: Modules allowed over the limit, with the reason (path relative to src/morphq).
MODULE_ALLOW: dict[str, str] = {
    "experiment/store/checkpoint.py": (
        "one concept, the checkpoint file: its format, every check of a file read back and the "
        "run directory's save/load; split only for this gate before (issue 17), with 16 "
        "private imports between the parts"
    ),
    "experiment/store/write.py": (
        "one concept, a run directory written: the file writers, write_run's staging and the "
        "RunWriter a command uses (rundir.py and runwriter.py were split only for this gate)"
    ),
}
#: Functions allowed over the limit (``path:qualified name``), with the reason.
FUNCTION_ALLOW: dict[str, str] = {}


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from the first statement after the docstring to the function's last line."""
    body = node.body
    first = body[0]
    if (
        len(body) > 1
        and isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        first = body[1]
    end = node.end_lineno if node.end_lineno is not None else node.lineno
    return end - first.lineno + 1


def _functions(tree: ast.AST) -> list[tuple[str, int]]:
    """(qualified name, body lines) of every function and method in a module's tree."""
    out: list[tuple[str, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                out.append((name, _body_lines(child)))
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return out


def measure(src: Path = SRC) -> tuple[dict[str, int], dict[str, int]]:
    """Lines of every module and body lines of every function under ``src``.

    Returns
    -------
    modules : dict
        ``"sub/module.py"`` -> physical lines.
    functions : dict
        ``"sub/module.py:Class.method"`` -> body lines after the docstring.
    """
    modules: dict[str, int] = {}
    functions: dict[str, int] = {}
    for path in sorted(src.rglob("*.py")):
        rel = path.relative_to(src).as_posix()
        text = path.read_text()
        modules[rel] = len(text.splitlines())
        for name, lines in _functions(ast.parse(text)):
            functions[f"{rel}:{name}"] = lines
    return modules, functions


def test_no_module_over_the_limit() -> None:
    modules, _ = measure()
    over = {k: v for k, v in modules.items() if v > MODULE_LIMIT and k not in MODULE_ALLOW}
    assert not over, f"modules over {MODULE_LIMIT} lines (split them by concept): {over}"


def test_no_function_over_the_limit() -> None:
    _, functions = measure()
    over = {k: v for k, v in functions.items() if v > FUNCTION_LIMIT and k not in FUNCTION_ALLOW}
    assert not over, f"functions over {FUNCTION_LIMIT} body lines: {over}"


def test_the_allow_lists_hold_only_what_is_still_over() -> None:
    modules, functions = measure()
    stale = [k for k in MODULE_ALLOW if modules.get(k, 0) <= MODULE_LIMIT]
    stale += [k for k in FUNCTION_ALLOW if functions.get(k, 0) <= FUNCTION_LIMIT]
    assert not stale, f"no longer over the limit (remove from the allow-list): {stale}"


def test_the_measure_skips_the_docstring() -> None:
    tree = ast.parse('def f():\n    """Doc.\n\n    More.\n    """\n    x = 1\n    return x\n')
    assert _functions(tree) == [("f", 2)]
    tree = ast.parse(
        "class C:\n    def m(self):\n        def g():\n            pass\n        g()\n"
    )
    assert _functions(tree) == [("C.m", 3), ("C.m.g", 1)]


def main(argv: list[str]) -> None:
    """Print the largest modules and the longest functions (``--all``: all over half the limit)."""
    modules, functions = measure()
    show_all = "--all" in argv
    for title, table, limit in (
        ("modules (lines)", modules, MODULE_LIMIT),
        ("functions (body lines after the docstring)", functions, FUNCTION_LIMIT),
    ):
        rows = sorted(table.items(), key=lambda kv: -kv[1])
        rows = [r for r in rows if r[1] > limit // 2] if show_all else rows[:15]
        print(f"{title}, limit {limit}:")
        for name, lines in rows:
            flag = " OVER" if lines > limit else ""
            print(f"  {lines:5d}  {name}{flag}")


if __name__ == "__main__":
    main(sys.argv[1:])
