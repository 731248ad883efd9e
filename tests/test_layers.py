"""The package's import graph: layers in one direction, no cycles.

Every `import drake_bridge...` in every module (at the top or inside a function) is read
from the source. A module imports from its own unit (its package, or itself), from lower
layers, and, in the lowest layers, from its layer's other units; the units of the station
/ perception / design layer and of the motion / sessions layer do not import each other;
and no chain of imports comes back to where it started."""

from __future__ import annotations

import ast
from pathlib import Path

import drake_bridge

PACKAGE = Path(drake_bridge.__file__).parent

# Lowest first. A unit is a top-level module or subpackage of drake_bridge.
LAYERS = (
    # lab, table and camera geometry, files, the options' allowed values
    ("lab", "geometry", "camera_model", "paths", "errors", "options", "jsonio", "outputs",
     "data_files", "cache"),
    ("scenario",),                                             # what exists, as data
    ("kinematics", "robot", "layout", "gripper"),                  # robot and where sticks lie
    ("station", "perception", "design", "visualization"),      # each on its own
    ("motion", "sessions"),       # planning; the station's own jobs (calibrate, perceive)
    ("task", "snapshot"),
    ("cli", "__init__"),
)
LAYER_OF = {unit: k for k, units in enumerate(LAYERS) for unit in units}
# Layers whose units stay apart (the station does not see through perception's eyes,
# perception does not render, a design does not simulate; the composition is above).
APART = (3, 4)


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def unit_of(module: str) -> str:
    return module.split(".")[0]


def imports_of(path: Path) -> set[str]:
    """The drake_bridge modules a source file imports (names relative to the package)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "drake_bridge":
                out.update(a.name for a in node.names)
            elif node.module.startswith("drake_bridge."):
                out.add(node.module.removeprefix("drake_bridge."))
        elif isinstance(node, ast.Import):
            out.update(a.name.removeprefix("drake_bridge.") for a in node.names
                       if a.name.startswith("drake_bridge."))
    return out


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports_of(p) for p in PACKAGE.rglob("*.py")}


def test_every_unit_has_a_layer():
    units = {unit_of(m) for m in graph()}
    assert units <= set(LAYER_OF), f"units with no layer: {sorted(units - set(LAYER_OF))}"


def test_imports_point_down():
    wrong = []
    for module, targets in graph().items():
        unit = unit_of(module)
        for target in targets:
            other = unit_of(target)
            if other == unit:
                continue
            if LAYER_OF[other] > LAYER_OF[unit] or (
                    LAYER_OF[other] == LAYER_OF[unit] and LAYER_OF[unit] in APART):
                wrong.append(f"{module} (layer {LAYER_OF[unit]}) imports {target} "
                             f"(layer {LAYER_OF[other]})")
    assert not wrong, "\n".join(sorted(wrong))


def test_no_import_cycles():
    g = graph()
    modules = set(g)

    def resolve(target: str) -> str | None:
        # `from drake_bridge.station import x` names the package; `import a.b.c` a module.
        while target and target not in modules:
            target = target.rpartition(".")[0]
        return target or None

    edges = {m: {r for t in ts if (r := resolve(t)) and r != m} for m, ts in g.items()}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(edges[m]):
            if state.get(t) == 1:
                cycles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not cycles, "\n".join(cycles)


def test_the_check_sees_a_wrong_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from drake_bridge.task.build import build\n"
                   "from drake_bridge import lab\n")
    assert imports_of(bad) == {"task.build", "lab"}


# The task unit's own layers, lowest first: the planner's policies in layers (choose over
# moves over put_down over a pure belief module over context and state), the planner
# system over them, the build over the planner, and the jobs that run builds on top.
TASK_LAYERS = (
    ("receding", "outcome", "events", "backends", "figures"),
    ("state",),
    ("belief",),                      # pure: the detection queries
    ("context",),
    ("put_down", "measure", "grip", "open_loop", "faults"),
    ("moves",),
    ("choose",),
    ("planner",),
    ("build",),
    ("golden", "campaign"),
)
TASK_LAYER_OF = {m: k for k, ms in enumerate(TASK_LAYERS) for m in ms}


def test_the_task_modules_import_only_below_them():
    task = {m.split(".")[1] for m in graph() if m.startswith("task.")}
    assert task <= set(TASK_LAYER_OF), f"task modules with no layer: " \
                                        f"{sorted(task - set(TASK_LAYER_OF))}"
    wrong = []
    for module, targets in graph().items():
        if not module.startswith("task."):
            continue
        mine = TASK_LAYER_OF[module.split(".")[1]]
        for target in targets:
            if target.startswith("task.") and TASK_LAYER_OF[target.split(".")[1]] >= mine:
                wrong.append(f"{module} (task layer {mine}) imports {target}")
    assert not wrong, "\n".join(sorted(wrong))


def test_the_belief_queries_need_no_planner():
    """belief.py imports nothing of the task but its state's tolerances."""
    targets = graph()["task.belief"]
    assert {t for t in targets if t.startswith("task.")} == {"task.state"}
