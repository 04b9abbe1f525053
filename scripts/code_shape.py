"""The shape of the code: modules over a line budget, the longest functions, the largest classes.

    python scripts/code_shape.py [ROOT] [--module-lines 400] [--function-lines 80]

Used to keep the layout readable (docs/architecture.md: conventions); prints what is over budget.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

PACKAGES = ("genie", "backend", "missions")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=".")
    ap.add_argument("--module-lines", type=int, default=400)
    ap.add_argument("--function-lines", type=int, default=80)
    ap.add_argument("--top", type=int, default=8)
    a = ap.parse_args()
    root = Path(a.root)
    modules, functions, classes = [], [], []
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            if "migrations" in path.parts:
                continue
            text = path.read_text()
            rel = path.relative_to(root)
            modules.append((len(text.splitlines()), str(rel)))
            tree = ast.parse(text)
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    functions.append((node.end_lineno - node.lineno + 1, f"{rel}:{node.name}"))
                if isinstance(node, ast.ClassDef):
                    methods = [n for n in node.body if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)]
                    attrs = {
                        t.attr
                        for n in ast.walk(node)
                        if isinstance(n, ast.Assign | ast.AnnAssign | ast.AugAssign)
                        for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
                        if isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name) and t.value.id == "self"
                    }
                    classes.append((len(methods), len(attrs), node.end_lineno - node.lineno + 1, f"{rel}:{node.name}"))
    print(f"modules over {a.module_lines} lines:")
    for n, name in sorted(modules, reverse=True):
        if n > a.module_lines:
            print(f"  {n:5d}  {name}")
    print(f"functions over {a.function_lines} lines:")
    for n, name in sorted(functions, reverse=True):
        if n > a.function_lines:
            print(f"  {n:5d}  {name}")
    print(f"largest classes (methods, self attributes, lines), top {a.top}:")
    for m, at, n, name in sorted(classes, reverse=True)[: a.top]:
        print(f"  {m:3d} methods {at:3d} attributes {n:5d} lines  {name}")


if __name__ == "__main__":
    main()
