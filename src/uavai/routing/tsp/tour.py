"""The tour of a route: re-ordering its hotspots by iterated local search (:mod:`uavai.routing.kernels`),
and the rules of that search - kick cap, stall rule, when the LK step and double-bridge kicks take
over, the candidate lists (docs/optimizer.md). On the extended nodes of a route (0 the depot, 1..n the
hotspots, n + 1 the start of an open path): from a distance matrix (:func:`reorder`) or from the
coordinates (:func:`reorder_points`).
"""

from __future__ import annotations

import time

import numpy as np

from uavai.routing.kernels.local_search import (
    improve_path,
    improve_tour,
    neighbour_lists_xy,
    optimise_points,
)
from uavai.routing.problem import take_nodes


def default_kicks(n: int, lk: bool | None = None) -> int:
    """ILS kick cap for ``n`` hotspots: :data:`KICKS_PER_NODE` n, or with the LK step (``lk``; None:
    :func:`default_lk` of the n + 1 nodes of the closed tour) :func:`lk_kicks_per_node` n (the stall
    rule may stop either earlier; docs/optimizer.md)."""
    if default_lk(n + 1) if lk is None else lk:
        return round(lk_kicks_per_node(n) * n)
    return KICKS_PER_NODE * n


def lk_kicks_per_node(n: int) -> float:
    """Kicks per node of the ILS with the LK step: with random-walk kicks (:func:`lk_kick` of the
    n + 1 nodes) :data:`WALK_KICKS_PER_NODE`; else 5 (n / 1000)^0.18, clipped to [5, 7.5] (5 up to
    1000 nodes, 6.7 at 5000, 7.5 from about 9500), with blocks of :func:`lk_kick_block` nodes: at
    n = 10,000 blocks of up to 100 nodes and 7.5 kicks per node gave tours 0.022 % shorter than blocks
    of 50 and 11 per node (4 seeds, paired; 0.114 % above LKH-3 on seeds 0-1, against 0.139 %) in
    about the same CPU, a kick of larger blocks costing more (about 330 against 230 microseconds;
    docs/optimizer.md, sixth round). With random-walk kicks up to :data:`WHOLE_TOUR_TO` nodes, where the
    LK step has no window (:func:`lk_window`), fewer: from :data:`WALK_KICKS_PER_NODE` at 500 nodes
    (where the window of 250 positions already covers the tour) down to :data:`WHOLE_TOUR_KICKS_PER_NODE`
    at 1000, about the CPU of the windowed search (docs/optimizer.md, "No window at N = 1000")."""
    if lk_kick(n + 1) == "walk":
        if lk_window(n + 1) == 0:
            f = min(1.0, max(0.0, (n - 500) / 500))
            return WALK_KICKS_PER_NODE + f * (WHOLE_TOUR_KICKS_PER_NODE - WALK_KICKS_PER_NODE)
        return WALK_KICKS_PER_NODE
    if TWO_LEVEL_FROM is not None and n + 1 >= TWO_LEVEL_FROM:
        return two_level_kicks_per_node(n)
    per_node = min(7.5, max(5.0, 5.0 * (n / 1000.0) ** 0.18))
    return BRIDGE_FACTOR_BEYOND_WALK * per_node if n + 1 > WALK_TO else per_node


def two_level_kicks_per_node(n: int) -> float:
    """Kicks per node of the ILS on the two-level list (from :data:`TWO_LEVEL_FROM` nodes): 7 at 2000
    nodes, rising linearly to 8 at 10,000 and constant beyond. The list's search without numba's
    reference counts (``uavai.jit.borrow``) costs 37-42 % less CPU per kick; 7 and 7.4 per node take
    about the CPU that 4 and 4.9 took before at 2000 and 5000 nodes, 8 at 10,000 about 27 s on the
    loaded machine, under the 30 s of the target (4 and 6.3 before: docs/optimizer.md, "The two-level
    list")."""
    return 7.0 + 1.0 * min(1.0, max(0.0, (n - 2000) / 8000.0))


def lk_window(m: int) -> int | None:
    """The LK step's window on ``m`` nodes (``optimise_points(lk_window=)``): 0, none (a non-closing
    move anywhere in the tour), with random-walk kicks up to :data:`WHOLE_TOUR_TO` nodes; else None,
    the default ``LK_WINDOW`` of 250 tour positions. At N = 1000 and about equal CPU the tours without
    the window were shorter on 36 of 60 seeds, longer on 22 (0.007-0.027 % shorter on average by seed
    set of 20), at 750 the same, at 1200 and 1500 longer (docs/optimizer.md, "No window at N = 1000")."""
    return 0 if lk_kick(m) == "walk" and m <= WHOLE_TOUR_TO else None


def lk_kick(m: int) -> str:
    """The kick of the ILS with the LK step on ``m`` nodes: ``"walk"`` (a double bridge cut after a
    random node and the ends of three random walks from it, ``optimise_points(kick="walk")``) from
    :data:`LK_FROM` to :data:`WALK_TO` nodes, else ``"bridge"`` (three adjacent blocks of up to
    :func:`lk_kick_block` nodes). Below :data:`LK_FROM` (the first tour of ``ils`` from
    :data:`TOUR_LK_FROM` nodes) ``"bridge"``: at 100 nodes the walk kick lost the tail at the stall
    rule's CPU (docs/optimizer.md, "The random-walk kick")."""
    return "walk" if LK_FROM is not None and LK_FROM <= m <= WALK_TO else "bridge"


def lk_kick_block(n: int) -> int:
    """Largest block of a double-bridge kick of the ILS with the LK step: 50 (n / 1000)^0.3 rounded,
    clipped to [50, 100] (50 up to 1000 nodes, 81 at 5000, 100 from 10,000; docs/optimizer.md, sixth
    round)."""
    return round(min(100.0, max(50.0, 50.0 * (n / 1000.0) ** 0.3)))


def default_lk(m: int, tour: bool = False) -> bool:
    """Whether the ILS on a tour of ``m`` nodes uses the LK step (depth :data:`LK_DEPTH`) and
    double-bridge kicks: from :data:`LK_FROM` nodes on; for the first tour of ``ils`` over every
    hotspot (``tour``) from :data:`TOUR_LK_FROM` nodes."""
    if tour and TOUR_LK_FROM is not None and m >= TOUR_LK_FROM:
        return True
    return LK_FROM is not None and m >= LK_FROM


def default_stall(n: int, lk: bool | None = None) -> int:
    """ILS stall rule: stop after this many kicks in a row without a shorter tour.

    With the LK step and double-bridge kicks (``lk``; None: :func:`default_lk` of the n + 1 nodes of
    the closed tour) 50 + n^2 / 100 (60 at n = 30, 150 at n = 100, 450 at n = 200; from about 500
    nodes the kick cap :func:`default_kicks` stops first); with 2-opt + Or-opt and segment swaps
    50 + n^2 / 40 (300 at n = 100).

    Quadratic because a kick is local: covering the whole tour once takes about n kicks, and the
    chance that one of them improves the best tour also falls about like 1 / n; a double bridge
    repaired by the LK step leaves a local optimum more often than a segment swap repaired by 2-opt
    and Or-opt, hence the smaller constant (docs/optimizer.md, "The tail at N = 100")."""
    if default_lk(n + 1) if lk is None else lk:
        return STALL_BASE + n * n // STALL_DIV_LK
    return STALL_BASE + n * n // STALL_DIV


KICKS_PER_NODE = 30
STALL_BASE = 50
STALL_DIV = 40
STALL_DIV_LK = 100
OR3OPT_FROM = 500
"""Or-3opt moves from this many nodes on (they cost 1.5-2x per kick; measured to pay at N = 1000,
not at N = 100)."""
LK_FROM: int | None = 500
"""From this many nodes the ILS's local search is the LK step with a sequential 3-opt basis move
(``optimise_points(lk_depth=LK_DEPTH)``, in place of Or-3opt) and its kicks double bridges
(``kick="bridge"``), with :func:`lk_kicks_per_node` kicks per node (measured better at equal CPU at
500, 1000 and 10,000 nodes; docs/optimizer.md, fourth round). None: never. The first tour of ``ils``
(over every hotspot, from the greedy start) uses it from :data:`TOUR_LK_FROM` nodes."""
TOUR_LK_FROM: int | None = 8
"""From this many nodes the first tour of ``ils`` (over every hotspot) is searched with the LK step and
double-bridge kicks, its stall rule :func:`default_stall` with ``lk``: at 100 hotspots 2-opt + Or-opt
with segment swaps ended above 0.1 % of the best tour on 21 of 150 runs (max 3.6 %), and still on 2
with 10,000 kicks; the LK step with double bridges on none (docs/optimizer.md, "The tail at N = 100").
The prize step's re-orders and warm starts (``initial``) keep :data:`LK_FROM`: they are short and
called many times (in-flight replanning), their CPU matters more than their tail. None: never."""
WALK_TO = 1500
"""Random-walk kicks up to this many nodes: at equal CPU measured better than the double bridge of
adjacent blocks at 500 and 1000 nodes, not at 2000 and 10,000 (docs/optimizer.md, "The random-walk
kick"; there the LK step's 250-position window, which keeps its flips short on the array tour, no
longer covers the tour, and the walk's new edges join nodes far apart in it)."""
TWO_LEVEL_FROM: int | None = 2000
"""From this many nodes the ILS with the LK step runs on a two-level list tour with random-walk kicks
(``optimise_points(tour_list="two-level", kick="walk")``, :mod:`uavai.routing.kernels.lk_two_level`):
no window on the LK step, so the walk's new edges, which join parts of the tour far apart in it, are
repaired by deep chains (docs/optimizer.md, "The two-level list"). None: never."""
WALK_KICKS_PER_NODE = 12.0
"""Kicks per node with random-walk kicks: a walk kick costs less to repair than a double bridge of
blocks of up to 50 nodes, and 6 per node took about the CPU of 5 per node of those (N = 1000); 12
since the kernels borrow their arrays (:func:`uavai.jit.borrow`: a kick costs about half of what it
did, 1.8-2.2 times less CPU at 500-1500 nodes, the same tours; docs/optimizer.md, "Reference
counts")."""
BRIDGE_FACTOR_BEYOND_WALK = 2.0
"""Beyond :data:`WALK_TO` nodes (up to :data:`TWO_LEVEL_FROM`) the array tour's double-bridge kicks per
node are twice 5 (n / 1000)^0.18: the formula was tuned when a kick cost twice what it costs with
borrowed arrays (docs/optimizer.md, "Reference counts"). Below :data:`LK_FROM` (the first tour of
``ils``, where the stall rule stops first) the formula as it is."""
WHOLE_TOUR_TO = 1100
"""Up to this many nodes the LK step with random-walk kicks has no window (:func:`lk_window`): measured
better at 1001 nodes, worse at 1201 and 1501."""
WHOLE_TOUR_KICKS_PER_NODE = 9.0
"""Kicks per node with random-walk kicks and no window at 1000 nodes and beyond (to
:data:`WHOLE_TOUR_TO`): a kick costs about 1.4 times the windowed one there, so 4.5 per node took
about the CPU of 6 (1.01-1.07 times on seeds 20-59); 9 since the kernels borrow their arrays (twice
as many kicks in about the CPU that 4.5 took, :data:`WALK_KICKS_PER_NODE`)."""
LK_DEPTH = 25
"""Most 3-opt basis moves in one LK chain."""
GREEDY_TAIL = 0.3
"""With the LK step, the last 30 % of the kicks keep a kicked tour only when it is not longer (the
walk, at ``ACCEPT`` until then, ends in a descent from its current tour: measured shorter tours at
1000 and 10,000 nodes, docs/optimizer.md, fifth round)."""
ALPHA_FROM: int | None = None
"""``candidates=None`` takes the alpha-nearness lists from this many nodes on (None: never; measured
not to pay in the present ILS, docs/optimizer.md)."""


CROSSOVER_FROM: int | None = 1000
"""From this many nodes up to :data:`CROSSOVER_TO` the first tour of ``ils`` may be the crossover of
three runs (:func:`crossover_search`; measured at 1001 nodes only). None: never."""
CROSSOVER_TO = 1100
"""Largest tour of :func:`default_crossover` (the LK step without window ends there,
:data:`WHOLE_TOUR_TO`)."""
CROSSOVER_STARTS = ("greedy", "hilbert", "nearest")
"""The start tours of :func:`crossover_search`'s parents: the greedy-edge tour, a Hilbert-curve order
(:func:`uavai.routing.kernels.crossover.hilbert_order`) and the nearest-neighbour tour from node 0:
three starts whose runs fall into different traps (two greedy starts fall into the same ones)."""
CROSSOVER_SHARE = 0.2
"""Each parent's share of the kick cap; the child gets the rest (0.4 with three parents)."""
CROSSOVER_SEED_STEP = 7919
"""Parent i searches with seed + i * this, the child with seed + (number of parents) * this."""
CROSSOVER_FINAL = True
"""The finished tour (the run from the child) crossed with each parent in turn: a region where a parent
still has the shorter route is taken from it, so never a longer tour (about 2 ms for the three at
N = 1000; shorter on 23 of 80 tuning runs and on 37 of 160 held-out ones, docs/optimizer.md, "Crossover
of three runs"). False: the tour of the run from the child."""


def default_crossover(m: int) -> bool:
    """Whether the first tour of ``ils`` over ``m`` nodes is :func:`crossover_search`: from
    :data:`CROSSOVER_FROM` to :data:`CROSSOVER_TO` nodes (the array tour)."""
    return CROSSOVER_FROM is not None and CROSSOVER_FROM <= m <= CROSSOVER_TO


def _start_tour(xy: np.ndarray, start: str, fixed_edge: tuple[int, int] | None) -> np.ndarray | None:
    """A start tour of :func:`crossover_search` (None: the greedy-edge tour of ``optimise_points``)."""
    from uavai.routing.kernels.crossover import hilbert_order, nearest_neighbour_order

    if start == "greedy":
        return None
    if start == "hilbert":
        return hilbert_order(xy, fixed_edge)
    return nearest_neighbour_order(xy, fixed_edge)


def crossover_search(xy: np.ndarray, tour: np.ndarray | None = None, *, max_kicks: int, seed: int,
                     fixed_edge: tuple[int, int] | None = None, neighbours: int = 10,
                     **options) -> np.ndarray:
    """``optimise_points(xy, None, max_kicks=..., seed=..., **options)`` in another form (a start
    ``tour`` given: ``optimise_points`` itself, one run): one ILS run
    per start of :data:`CROSSOVER_STARTS` with :data:`CROSSOVER_SHARE` of the kicks each, crossed
    (:func:`uavai.routing.kernels.crossover.crossover`: per region where they differ the shorter
    parent's route, taken together so that the child is one tour), then an ILS run from the child
    with the rest of the kicks (0.4 of them), its tour crossed with each parent again
    (:data:`CROSSOVER_FINAL`). Runs from different starts fall into different traps
    (at N = 1000 one region of about 180 nodes with about 100 edges unlike LKH-3's, lab notes
    2026-12-25-routing-4); the child takes each region from the parent that escaped it
    (docs/optimizer.md, "Crossover of three runs": at N = 1000 and the CPU of one run with 8 % more
    kicks, 160 held-out runs 0.019 / 0.106 / 0.169 % above the best known (median / p95 / max)
    against 0.024 / 0.185 / 0.253 %). ``xy`` points (not a table of flights) and no time limit; else
    one run."""
    from uavai.routing.kernels.crossover import crossover

    xy = np.ascontiguousarray(xy, dtype=np.float64)
    if (tour is not None or options.get("time_limit_s") is not None or xy.ndim != 2 or xy.shape[1] != 2
            or len(xy) < 8):
        return optimise_points(xy, tour, max_kicks=max_kicks, seed=seed, fixed_edge=fixed_edge,
                               neighbours=neighbours, **options)
    share = round(CROSSOVER_SHARE * max_kicks)
    parents = []
    for i, start in enumerate(CROSSOVER_STARTS):
        tour = _start_tour(xy, start, fixed_edge)
        parents.append(optimise_points(xy, tour, max_kicks=share, seed=seed + i * CROSSOVER_SEED_STEP,
                                       fixed_edge=fixed_edge, neighbours=neighbours, **options))
    neigh = neighbour_lists_xy(xy, neighbours)
    child = parents[0]
    for other in parents[1:]:
        child, _ = crossover(xy, child, other, neigh, fixed_edge=fixed_edge)
    tour = optimise_points(xy, child, max_kicks=max_kicks - len(parents) * share,
                           seed=seed + len(parents) * CROSSOVER_SEED_STEP, fixed_edge=fixed_edge,
                           neighbours=neighbours, **options)
    if CROSSOVER_FINAL:
        for other in parents:
            tour, _ = crossover(xy, tour, other, neigh, fixed_edge=fixed_edge)
    return tour


def default_candidates(m: int) -> str:
    """The candidate lists of the ILS on ``m`` nodes: ``"alpha"`` from :data:`ALPHA_FROM`, else
    ``"nearest"``."""
    return "alpha" if ALPHA_FROM is not None and m >= ALPHA_FROM else "nearest"
"""Kick cap (:func:`default_kicks`) and stall rule (:func:`default_stall`) constants, tuned with
benchmarks/optimizer.py (docs/optimizer.md)."""


def reorder(d: np.ndarray, route: np.ndarray, n: int, *, kicks: int, seed: int, neighbours: int,
            or_opt: bool, has_start: bool, accept: float = 0.0) -> np.ndarray:
    """Re-order the hotspots of ``route`` by local search on the extended distances ``d``.

    Closed tour depot -> route -> depot, or with a start the path start -> route -> depot with both
    ends fixed. Node ids in ``d``: 0 depot, 1..n hotspots, n + 1 the start.
    """
    route = np.asarray(route, dtype=np.int64)
    if len(route) < 2:
        return route
    if has_start:
        nodes = np.concatenate([[n + 1], route + 1, [0]])
        sub = np.ascontiguousarray(d[np.ix_(nodes, nodes)])
        out = improve_path(sub, np.arange(len(nodes)), max_kicks=kicks, seed=seed,
                           neighbours=neighbours, or_opt=or_opt, accept=accept)
        return nodes[out[1:-1]] - 1
    nodes = np.concatenate([[0], route + 1])
    sub = np.ascontiguousarray(d[np.ix_(nodes, nodes)])
    out = improve_tour(sub, np.arange(len(nodes)), max_kicks=kicks, seed=seed,
                       neighbours=neighbours, or_opt=or_opt, accept=accept)
    out = np.roll(out, -int(np.flatnonzero(out == 0)[0]))
    return nodes[out[1:]] - 1


def _lk_options(lk: bool | None, m: int) -> dict:
    """The ``optimise_points`` options of the LK step (``lk``; None: :func:`default_lk` of ``m``): depth
    :data:`LK_DEPTH`, the kick :func:`lk_kick` (double bridges of blocks of up to
    :func:`lk_kick_block` nodes, or random-walk double bridges), the last :data:`GREEDY_TAIL` of the
    kicks greedy, the window :func:`lk_window`."""
    if default_lk(m) if lk is None else lk:
        opts = {"lk_depth": LK_DEPTH, "kick": lk_kick(m), "greedy_tail": GREEDY_TAIL,
                "kick_block": lk_kick_block(m), "lk_window": lk_window(m)}
        if TWO_LEVEL_FROM is not None and m >= TWO_LEVEL_FROM:        # the large-N switch
            opts.update(tour_list="two-level", kick="walk")
        return opts
    return {}


def reorder_points(pts: np.ndarray, route: np.ndarray, n: int, *, kicks: int, stall: int, seed: int,
                   has_start: bool, accept: float, deadline: float | None = None,
                   candidates: str | None = None, lk: bool | None = None) -> np.ndarray:
    """:func:`reorder` on the extended points ``pts`` (:func:`uavai.routing.prize.step.extended_points`):
    ILS from the route's order with distances from coordinates (no matrix)."""
    route = np.asarray(route, dtype=np.int64)
    if len(route) < 2:
        return route
    time_limit = None if deadline is None else max(deadline - time.perf_counter(), 1e-6)
    if has_start:
        nodes = np.concatenate([[n + 1], route + 1, [0]])
        m = len(nodes)
        out = optimise_points(take_nodes(pts, nodes), np.arange(m), max_kicks=kicks, stall_kicks=stall,
                              seed=seed,
                              fixed_edge=(m - 1, 0), accept=accept, or3opt=m >= OR3OPT_FROM,
                              time_limit_s=time_limit, candidates=candidates or default_candidates(m),
                              **_lk_options(lk, m))
        out = np.roll(out, -int(np.flatnonzero(out == 0)[0]))
        if out[-1] != m - 1:
            out[1:] = out[1:][::-1]
        return nodes[out[1:-1]] - 1
    nodes = np.concatenate([[0], route + 1])
    out = optimise_points(take_nodes(pts, nodes), np.arange(len(nodes)), max_kicks=kicks, stall_kicks=stall,
                          seed=seed, accept=accept, or3opt=len(nodes) >= OR3OPT_FROM,
                          time_limit_s=time_limit, candidates=candidates or default_candidates(len(nodes)),
                          **_lk_options(lk, len(nodes)))
    out = np.roll(out, -int(np.flatnonzero(out == 0)[0]))
    return nodes[out[1:]] - 1


def first_tour(xy: np.ndarray, *, kicks: int, stall: int, seed: int, accept: float, lk: bool | None,
               fixed_edge: tuple[int, int] | None = None, neighbours: int = 10,
               time_limit_s: float | None = None, candidates: str | None = None, **options) -> np.ndarray:
    """The first tour of ``ils`` over all the ``m = len(xy)`` points, from the greedy-edge start: with
    the LK step (``lk`` true) from :data:`CROSSOVER_FROM` to :data:`CROSSOVER_TO` nodes
    :func:`crossover_search`, else one run of ``optimise_points``; Or-3opt from :data:`OR3OPT_FROM`
    nodes, the candidate lists ``candidates`` (None: :func:`default_candidates`) and the LK step's
    options of the size (:func:`_lk_options` of ``lk``; None: :func:`default_lk` of ``m``, one run).
    ``options`` override those options (the benchmarks' variants). ``kicks``, ``stall``: the kick cap
    and the stall rule."""
    m = len(xy)
    opts = {"or3opt": m >= OR3OPT_FROM, "candidates": candidates or default_candidates(m),
            **_lk_options(lk, m), **options}
    search = crossover_search if lk and default_crossover(m) else optimise_points
    return search(xy, None, max_kicks=kicks, stall_kicks=stall, seed=seed, fixed_edge=fixed_edge,
                  neighbours=neighbours, accept=accept, time_limit_s=time_limit_s, **opts)
