"""Whether a command's numba kernels are compiled or run in the interpreter (:mod:`uavai.jit`)."""

from __future__ import annotations

import click

#: A one-off ``uavai solve`` of at most this many hotspots runs the numba kernels' Python code in the
#: interpreter (:func:`uavai.jit.interpret`): 35 ms of work at 20 hotspots, 0.1 s at 50, 0.35 s at 100,
#: against about 0.4 s of numba's import and kernel loading (10-15 s of compiling on a fresh install);
#: 2 s at 150 (docs/optimizer.md, "Fixed costs of a call").
INTERPRET_MAX_HOTSPOTS = 100
#: ... and at most this many under a completion-time budget (the exact solver's range; beyond it the
#: budgeted search takes 0.4-2 s interpreted).
INTERPRET_MAX_BUDGETED = 12
#: ... and a one-off ``uavai plan`` of at most this many (interpreted, ``ain`` plans 20 hotspots in
#: 0.1 s, 50 in 0.17 s, 100 in 0.8 s; ``ql`` and ``ain-paper`` in under 15 ms at 100).
INTERPRET_MAX_PLANNED = 50
#: ... and a one-off fleet solve (``--uavs K``) of at most this many (interpreted 0.28 s of work at 20
#: hotspots and 3 UAVs, 0.55 s at 30, against 0.1 s compiled after about 0.4 s of loading, 7 s of
#: compiling on a fresh install).
INTERPRET_MAX_FLEET = 20


def one_shot(ctx: click.Context) -> bool:
    """Whether the command runs alone in its process (``uavai ...`` or ``python -m uavai ...`` from a
    shell, i.e. :func:`main` reading ``sys.argv``), not called by a program that runs more."""
    obj = ctx.find_root().obj
    return isinstance(obj, dict) and bool(obj.get("one_shot"))


def interpret_if_small(n_hotspots: int, budget: bool, limit: int = INTERPRET_MAX_HOTSPOTS) -> bool:
    """Interpret the kernels (:func:`uavai.jit.interpret`) for a command on ``n_hotspots`` hotspots
    (under a budget or not) small enough that compiling or loading them costs more than running them
    in the interpreter (at most ``limit``, :data:`INTERPRET_MAX_BUDGETED` under a budget). Returns
    whether they are interpreted."""
    from uavai import jit

    if n_hotspots <= (min(limit, INTERPRET_MAX_BUDGETED) if budget else limit):
        return jit.interpret()
    return jit.interpreting()


#: Seconds a command spends compiling numba's kernels on a fresh install (empty numba cache) on an
#: idle 2-core machine, measured (docs/lab/2026-12-25-first-run-2.md: ``reproduce`` 24 s of wall in
#: two processes, a first ``solve`` of 1000 hotspots 15 s); said once on stderr when it compiles
#: (:func:`uavai.jit.announce_compiling`). Other commands: :data:`COMPILE_DEFAULT_S`.
COMPILE_S = {"reproduce": 25, "solve": 20, "plan": 15, "mission": 30, "train": 5, "sweep": 60}
COMPILE_DEFAULT_S = 20


def announce(args: list[str]) -> None:
    """Have the command of ``args`` (the command line after ``uavai``) say on stderr that it compiles
    numba's kernels, once, when it does."""
    from uavai import jit

    name = next((a for a in args if not a.startswith("-")), "")
    jit.announce_compiling(COMPILE_S.get(name, COMPILE_DEFAULT_S))
