"""The package's layout is its pipeline: imports point down it only, with no circles, and no planner
imports another planner (their shared steps live in ``uavai.planners.active_inference``)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "uavai"

#: Stage of each subpackage, in pipeline order; the root nouns (errors, params, ...) come first and
#: the edges (command line, environments, viewer) last.
STAGES = ["", "network", "routing", "learning", "planners", "mission", "experiments"]
EDGES = {"cli", "env", "viewer"}


def _module(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every ``uavai...`` module imported anywhere in ``path`` (also inside functions)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "uavai")
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] == "uavai":
                out.add(node.module)
                out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def _stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and (SRC / parts[1]).is_dir()) else ""


def _rank(stage: str) -> int:
    return len(STAGES) if stage in EDGES else STAGES.index(stage)


def _graph() -> dict[str, set[str]]:
    modules = {_module(p): p for p in SRC.rglob("*.py")}
    return {m: {i for i in _imports(p) if i in modules} for m, p in modules.items()}


def test_every_subpackage_is_a_known_stage() -> None:
    for path in SRC.iterdir():
        if path.is_dir() and (path / "__init__.py").exists():
            assert path.name in STAGES or path.name in EDGES, f"{path.name}: add it to the pipeline's stages"


def test_imports_point_down_the_pipeline() -> None:
    wrong = []
    for module, imported in _graph().items():
        if module in ("uavai", "uavai.__main__"):   # the top-level API and ``python -m uavai``
            continue
        for other in imported:
            if other != "uavai" and _rank(_stage(other)) > _rank(_stage(module)):
                wrong.append(f"{module} -> {other}")
    assert wrong == []


def test_no_planner_imports_another_planner() -> None:
    # modules of uavai.planners that are no planner: the protocol, the registry, the shared steps
    # (active inference; the fleet machinery, which makes single-UAV planners by name)
    shared = {"uavai.planners", "uavai.planners.base", "uavai.planners.registry",
              "uavai.planners.active_inference", "uavai.planners.fleet"}
    wrong = [f"{m} -> {o}" for m, imported in _graph().items() if m.startswith("uavai.planners.")
             and m not in shared for o in imported if o.startswith("uavai.planners") and o not in shared]
    assert wrong == []


def test_no_import_circle_between_modules() -> None:
    graph = {m: {o for o in imp if o != "uavai"} for m, imp in _graph().items() if m != "uavai"}
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(m: str, path: list[str]) -> bool:
        state[m] = 1
        for o in sorted(graph.get(m, ())):
            if state.get(o) == 1:
                cycle.extend([*path[path.index(o):], o] if o in path else [m, o])
                return True
            if state.get(o) is None and visit(o, [*path, o]):
                return True
        state[m] = 2
        return False

    for m in sorted(graph):
        if state.get(m) is None and visit(m, [m]):
            break
    assert cycle == []


#: The layers of ``uavai.routing``, lowest first: the TSPWP problem and the shared kernels, then one
#: package a problem (the tour, prize collecting, the fleet), then the solvers that compose them.
ROUTING_LAYERS = [{"problem", "kernels"}, {"tsp", "prize", "fleet"}, {"solvers"}]


def test_routing_packages_are_layered_by_problem() -> None:
    layer = {p: i for i, ps in enumerate(ROUTING_LAYERS) for p in ps}
    wrong = []
    for module, imported in _graph().items():
        if not module.startswith("uavai.routing."):
            continue
        own = module.split(".")[2]
        assert own in layer, f"{module}: add its package to ROUTING_LAYERS"
        for other in imported:
            if other == "uavai.routing":             # the face is for users, not for routing itself
                wrong.append(f"{module} -> {other}")
            elif other.startswith("uavai.routing."):
                theirs = other.split(".")[2]
                if theirs != own and layer[theirs] >= layer[own]:
                    wrong.append(f"{module} -> {other}")
    assert wrong == []
