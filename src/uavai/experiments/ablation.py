"""The static evaluation seen twice more: the world-model ablation and the paper's similarity.

- :func:`static_ablation`: ``ain`` and ``ain-paper`` plan the static instances with the trained world
  model, with a model learned from 1 demonstration, and with the trained model's Pi shuffled over the
  letters (:func:`uavai.experiments.deadline.shuffled_pi`); flight distance and completion time against
  the optimizer's route of the same instance (read from the results), and how often the route is the
  trained model's.
- :func:`similarity_section`: the similarity to the optimizer's word in both normalisations,
  100 (1 - D / max(|w|, |w'|)) (the results' column) and 100 (1 - D / (|w| + |w'|)), beside the floor of
  each (random orders of the optimizer's letters), checked against the paper's 50-80 % at every N.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uavai.experiments.figures import label
from uavai.experiments.metrics import random_order_similarity, similarities, similarity
from uavai.experiments.runner import REFERENCE, instance_scenario
from uavai.routing import Problem, route_metrics

Row = dict[str, Any]

#: Planners and model variants of the ablation.
ABLATION_PLANNERS = ("ain", "ain-paper", "ql")
VARIANTS = ("trained", "1-demo", "shuffled-pi", "model-free")
#: Variants a planner is not run with: modified-QL has no model-free form (its Q-table is its model).
SKIP = {("ql", "model-free")}
#: Sizes (those the run has) and most instances per N of the static ablation.
ABLATION_HOTSPOTS = (20, 50, 100)
ABLATION_INSTANCES = 10
#: The paper's similarity range for AIn (Fig. 6, read by eye).
PAPER_RANGE = (50.0, 80.0)


def same_tour(route: Any, other: Any) -> bool:
    """Whether two routes are the same tour: equal, or one the other reversed (a reversed tour has the
    same cost; docs/model.md §3)."""
    if other is None:
        return False
    a, b = np.asarray(route), np.asarray(other)
    return bool(np.array_equal(a, b) or np.array_equal(a[::-1], b))


def _routes(rows: Sequence[Row]) -> dict[tuple[int, int, str], Row]:
    return {(int(r["n_hotspots"]), int(r["instance"]), str(r["method"])): r for r in rows}


def static_ablation(rows: Sequence[Row], config: Any, bundles: dict[str, Any]) -> list[Row]:
    """One row per (N, instance, planner, variant) on the static instances the results hold."""
    from uavai.planners import make_planner

    idx = _routes(rows)
    ns = [n for n in ABLATION_HOTSPOTS if n in config.hotspots] or [max(config.hotspots)]
    out = []
    for n in ns:
        for i in range(min(config.instances, ABLATION_INSTANCES)):
            ref = idx.get((n, i, REFERENCE))
            if ref is None:
                continue
            scen = instance_scenario(config, n, i)
            pos = {h: k for k, h in enumerate(scen.ids)}
            opt_route = np.array([pos[h] for h in ref["route"].split()], dtype=np.int64)
            problem = Problem.from_scenario(scen)
            opt = route_metrics(problem, opt_route)
            for planner in ABLATION_PLANNERS:
                trained_route = None
                for variant in VARIANTS:
                    bundle = bundles.get(variant)
                    if bundle is None or (planner, variant) in SKIP or (
                            planner == "ql" and "qtable" not in (getattr(bundle, "extra", {}) or {})):
                        continue
                    route = make_planner(planner, bundle, seed=int(ref["planner_seed"])).plan(scen)
                    m = route_metrics(problem, route)
                    if variant == "trained":
                        trained_route = route
                    out.append({"n_hotspots": n, "instance": i, "method": planner, "variant": variant,
                                "distance_ratio": m.distance_m / opt.distance_m,
                                "time_ratio": m.completion_time_s / opt.completion_time_s,
                                "similarity_pct": similarity(route, opt_route),
                                "same_as_trained": same_tour(route, trained_route)})
    return out


def ablation_table(ab: Sequence[Row]) -> str:
    lines = ["| planner | world model | N | flight distance / optimizer's (median) | completion time / "
             "optimizer's (mean) | similarity (%) | same tour as the trained model's (up to reversal) |",
             "|---|---|---:|---:|---:|---:|---:|"]
    keys = list(dict.fromkeys((r["method"], r["variant"], r["n_hotspots"]) for r in ab))
    keys.sort(key=lambda k: (ABLATION_PLANNERS.index(k[0]), VARIANTS.index(k[1]), k[2]))
    for m, v, n in keys:
        mine = [r for r in ab if (r["method"], r["variant"], r["n_hotspots"]) == (m, v, n)]
        same = 100 * np.mean([r["same_as_trained"] for r in mine])
        lines.append(f"| {label(m)} | {v} | {n} | {np.median([r['distance_ratio'] for r in mine]):.3f} | "
                     f"{np.mean([r['time_ratio'] for r in mine]):.4f} | "
                     f"{np.mean([r['similarity_pct'] for r in mine]):.1f} | {same:.0f} % |")
    return "\n".join(lines) + "\n"


def ablation_reading(ab: Sequence[Row]) -> list[str]:
    out = []
    for m in ABLATION_PLANNERS:
        parts = []
        for v in VARIANTS[1:]:
            mine = [r for r in ab if r["method"] == m and r["variant"] == v]
            base = {(r["n_hotspots"], r["instance"]): r for r in ab
                    if r["method"] == m and r["variant"] == "trained"}
            if not mine or not base:
                continue
            diff = [r["distance_ratio"] - base[(r["n_hotspots"], r["instance"])]["distance_ratio"]
                    for r in mine]
            same = 100 * np.mean([r["same_as_trained"] for r in mine])
            parts.append(f"{v}: the same tour (up to reversal) on {same:.0f} % of instances, flight-distance "
                         f"ratio {np.mean(diff):+.3f} on average against the trained model")
        if parts:
            out.append(f"- {label(m)}: " + "; ".join(parts) + ".")
    return out


def similarity_rows(rows: Sequence[Row], seed: int = 0, samples: int = 20) -> list[Row]:
    """Per (N, method): mean similarity in both normalisations and the random-order floor of each."""
    idx = _routes(rows)
    ns = sorted({k[0] for k in idx})
    methods = [m for m in dict.fromkeys(k[2] for k in idx) if m != REFERENCE]
    out = []
    for n in ns:
        floors = []
        per: dict[str, list[tuple[float, float]]] = {m: [] for m in methods}
        for (nn, i, m), r in idx.items():
            if nn != n or m != REFERENCE:
                continue
            opt = r["route"].split()
            floors.append(random_order_similarity(opt, np.random.default_rng([seed, n, i]), samples))
            for meth in methods:
                other = idx.get((n, i, meth))
                if other is not None:
                    w = other["route"].split()
                    per[meth].append(similarities(w, opt))
        fl = np.mean(floors, axis=0) if floors else (np.nan, np.nan)
        for m in methods:
            if per[m]:
                v = np.mean(per[m], axis=0)
                out.append({"n_hotspots": n, "method": m, "max_pct": float(v[0]), "sum_pct": float(v[1]),
                            "floor_max_pct": float(fl[0]), "floor_sum_pct": float(fl[1])})
    return out


def similarity_section(rows: Sequence[Row], seed: int = 0) -> str:
    """Markdown: both normalisations and their floors per N, and the paper's range checked at every N."""
    sim = similarity_rows(rows, seed)
    if not sim:
        return "No learned method was run."
    lo, hi = PAPER_RANGE
    lines = ["| N | method | 1 - D/max (%) | random order, 1 - D/max (%) | 1 - D/(abs w + abs w') (%) | "
             "random order, 1 - D/(abs w + abs w') (%) |", "|---:|---|---:|---:|---:|---:|"]
    for s in sim:
        lines.append(f"| {s['n_hotspots']} | {label(s['method'])} | {s['max_pct']:.1f} | "
                     f"{s['floor_max_pct']:.1f} | {s['sum_pct']:.1f} | {s['floor_sum_pct']:.1f} |")
    reading = []
    for m in ("ain-paper", "ain"):
        mine = [s for s in sim if s["method"] == m]
        if not mine:
            continue
        for key, name in (("max_pct", "1 - D/max"), ("sum_pct", "1 - D/(|w| + |w'|)")):
            inside = [s["n_hotspots"] for s in mine if lo <= s[key] <= hi]
            floor_key = "floor_" + key
            above = [s["n_hotspots"] for s in mine if s[key] > s[floor_key] + 1.0]
            reading.append(
                f"- {label(m)}, {name}: {min(s[key] for s in mine):.1f} to "
                f"{max(s[key] for s in mine):.1f} % "
                f"over N = {', '.join(str(s['n_hotspots']) for s in mine)}; inside the paper's "
                f"{lo:.0f}-{hi:.0f} % at {len(inside)} of {len(mine)} N"
                f"{' (' + ', '.join(map(str, inside)) + ')' if inside and len(inside) < len(mine) else ''}; "
                f"more than 1 point above a random order at {len(above)} of {len(mine)} N.")
    note = ("The paper's Fig. 6 gives no formula. 1 - D/(|w| + |w'|) is at least 50 % for two words "
            "of the same letters whatever their order, so a range of 50-80 % in it says little unless "
            "it is compared with the random-order floor beside it; the reading below says which "
            "normalisation lands in the paper's range, at which N.")
    return "\n".join(lines) + "\n\n" + note + "\n\n" + "\n".join(reading)


def ablation_section(rows: Sequence[Row], config: Any, models: dict[str, str]) -> str:
    """Markdown of the static ablation (models: "trained", "1-demo" files)."""
    from uavai.experiments.deadline import shuffled_pi
    from uavai.learning.model_io import load_model

    bundles = {k: load_model(p) for k, p in models.items()}
    if "trained" in bundles:
        from uavai.experiments.learning import prior_bundle

        bundles["shuffled-pi"] = shuffled_pi(bundles["trained"], config.seed)
        bundles["model-free"] = prior_bundle(bundles["trained"], 0.0)
    ab = static_ablation(rows, config, bundles)
    if not ab:
        return "Not run: no static results to compare with."
    meta = bundles["trained"].meta if "trained" in bundles else {}
    demo = meta.get("demonstrator", "exact")
    why = ("our deviation: the paper solves its demonstrations with 2-opt" if demo == "exact"
           else "the paper's")
    head = (f"The trained model learned from {meta.get('examples', '?')} demonstrations solved by "
            f"the **{demo}** demonstrator ({why}, §3.1). Against it: a model from 1 demonstration "
            "(almost every letter novel: the channel-model prior), the trained model with Pi "
            "shuffled over the letters (the same predictions, wrong transitions) and the model-free "
            "baseline (the trained model knowing no letter: every hotspot inserted as a novel letter, and "
            "the same local search). "
            "Same static instances (the first ones of each N), same planner seeds; two routes are the same "
            "tour when equal or reversed.\n\n")
    return head + "\n".join(ablation_reading(ab)) + "\n\n" + ablation_table(ab)


__all__ = ["ABLATION_PLANNERS", "VARIANTS", "ablation_section", "ablation_table", "similarity_rows",
           "similarity_section", "static_ablation"]
