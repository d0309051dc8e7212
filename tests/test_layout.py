"""The package's architecture, checked from its source: every module documented, no imports
hidden inside functions, no import cycles, and each layer importing only from the layers below
it (the order nonstop_mav/__init__.py and README's Layout describe)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "nonstop_mav"

# What each part may import from the rest of the package (itself always allowed).
ALLOWED = {
    "errors": set(),
    "files": {"errors"},
    "physics": set(),
    "paper": {"physics"},
    "carriers": {"physics", "errors"},
    "mavlink": {"physics", "carriers.base", "errors", "files"},
    "mission": {"physics", "paper", "carriers.models", "carriers.sensing", "carriers.model_error", "mavlink.conventions",
                "mavlink.dialects", "errors", "files"},
    "planner": {"physics", "paper", "mission", "errors", "files"},
    "sim": {"physics", "paper", "carriers", "planner", "files"},
    "plots": {"mission", "planner", "sim"},
    "control": {"physics", "paper", "planner", "carriers.autopilot"},  # stack: a companion flies the autopilot's law
    "flight": {"physics", "carriers", "control", "mavlink", "mission", "planner", "plots", "sim", "errors", "files"},
    "campaign": {"carriers.models", "carriers.jsbsim_carrier", "physics", "flight", "mission", "planner", "plots", "errors", "files"},
    "cli": {"campaign", "carriers.factory", "flight", "mission", "mavlink.conventions", "mavlink.dialects", "mavlink.signing",
            "mavlink.streamer", "planner", "plots", "errors", "__init__"},
    "__main__": {"cli"},
    "__init__": set(),
}


def modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(PKG).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def imports_of(name: str, path: Path) -> list[tuple[str, int, bool]]:
    """(imported nonstop_mav module, line, inside a function) for every import in a module."""
    tree = ast.parse(path.read_text())
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = []

    def visit(node, in_func):
        for child in ast.iter_child_nodes(node):
            f = in_func or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.ImportFrom):
                if child.level:
                    parent = base[: len(base) - (child.level - 1)] if child.level > 1 else base
                    target = ".".join(parent + ([child.module] if child.module else []))
                    for a in child.names:
                        full = f"{target}.{a.name}" if target else a.name
                        found.append((full, child.lineno, f))
                elif child.module and child.module.split(".")[0] == "nonstop_mav":
                    for a in child.names:
                        found.append((child.module[len("nonstop_mav."):] + "." + a.name, child.lineno, f))
                elif f:
                    found.append(("<stdlib or third party>", child.lineno, f))
            elif isinstance(child, ast.Import):
                for a in child.names:
                    if a.name.split(".")[0] == "nonstop_mav":
                        found.append((a.name[len("nonstop_mav."):], child.lineno, f))
                    elif f:
                        found.append(("<stdlib or third party>", child.lineno, f))
            visit(child, f)

    visit(tree, False)
    return found


def resolve(target: str, mods: dict[str, Path]) -> str | None:
    """The module an import names (`pkg.mod.Name` -> `pkg.mod`)."""
    parts = target.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in mods:
            return cand
    return None


MODS = modules()
GRAPH = {m: sorted({r for t, _, _ in imports_of(m, p) if (r := resolve(t, MODS)) and r != m}) for m, p in MODS.items()}


def part(mod: str) -> str:
    return mod.split(".")[0] if mod else "__init__"


@pytest.mark.parametrize("mod", sorted(MODS))
def test_every_module_says_what_it_is(mod):
    assert ast.get_docstring(ast.parse(MODS[mod].read_text())), f"{mod} has no module docstring"


def test_no_imports_hidden_inside_functions():
    hidden = [f"{m}:{line} imports {t}" for m, p in MODS.items() for t, line, inside in imports_of(m, p) if inside]
    assert hidden == []


def test_no_import_cycles():
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m):
        state[m] = 1
        stack.append(m)
        for d in GRAPH[m]:
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                dfs(d)
        stack.pop()
        state[m] = 2

    for m in GRAPH:
        if m not in state:
            dfs(m)


def test_each_layer_imports_only_from_the_layers_below():
    bad = []
    for m, deps in GRAPH.items():
        p = part(m)
        allowed = ALLOWED[p]
        for d in deps:
            if part(d) == p:
                continue
            if not any(d == a or d.startswith(a + ".") or (a == "__init__" and d == "") for a in allowed):
                bad.append(f"{m} imports {d}")
    assert bad == []


def test_the_checks_see_a_violation(tmp_path):
    """The checker itself: a module importing upwards, inside a function, is caught."""
    src = (PKG / "mavlink" / "streamer.py").read_text() + "\n\ndef _bad():\n    from ..planner.plan_file import load_plan\n    return load_plan\n"
    probe = tmp_path / "streamer.py"
    probe.write_text(src)
    tree_imports = imports_of("mavlink.streamer", probe)
    inside = [t for t, _, f in tree_imports if f]
    assert inside == ["planner.plan_file.load_plan"]
    assert resolve(inside[0], MODS) == "planner.plan_file" and "planner" not in ALLOWED["mavlink"]
