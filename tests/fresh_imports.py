"""Test helper: which modules a fresh interpreter loads when it imports some modules."""

import ast
import subprocess
import sys


def loaded_modules(imports: str, roots: tuple[str, ...]) -> list[str]:
    """The modules under `roots` (top-level names, or full module names) loaded by `import <imports>`."""
    code = (f"import sys, {imports}; roots = {roots!r}; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in roots or m in roots))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return ast.literal_eval(out.stdout)
