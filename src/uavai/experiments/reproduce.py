"""The whole evaluation of the paper (§4, Figs. 4-6) in one call: train or load the model, run every
method on the docs/model.md §6 test instances, draw the figures from the results, write the report.

Outputs in ``out_dir``: ``results.csv`` (one row per instance and method), ``run.json`` (every
parameter of the run; a rerun with other parameters into the same folder is refused, a rerun with
the same ones resumes), ``trajectories.png`` (Fig. 4), ``sum_rate_completion.png`` (Fig. 5),
``similarity.png`` (Fig. 6), ``energy.png`` (docs/energy.md), ``ql_learning_curve.csv`` / ``.png``,
``dynamic.csv`` / ``.png`` (the
dynamic-mission experiment of :mod:`uavai.experiments.dynamic`), and ``report.md``.

The model (demonstrations, world model, Q-table) is cached in ``cache_dir`` under a key made of
every parameter that shapes it, so a second run, or another ``out_dir``, reuses it.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavai import __version__
from uavai.errors import UavaiError
from uavai.experiments.runner import PAPER_METHODS, REFERENCE, ExperimentConfig, read_results, run_experiment
from uavai.fileio import atomic_write, remove_stale_temporaries, write_json
from uavai.params import (
    MAX_EXAMPLES,
    MAX_WORKERS,
    ChannelParams,
    ScenarioParams,
    TSPWPParams,
    UAVParams,
    check_int,
)

#: The files a reproduction reads and writes in its folder (``fnmatch`` patterns).
OUTPUT_FILES = ("results.csv", "results.parquet", "run.json", "report.md", "*.png", "ql_learning_curve.csv",
                "dynamic.csv")

#: The paper's configuration (docs/model.md §3, §6).
FULL = {"examples": 5000, "hotspots": tuple(range(10, 101, 10)), "instances": 50}
#: ``--quick``: a small configuration that finishes in under a minute on 2 cores.
QUICK = {"examples": 500, "hotspots": (10, 20, 50), "instances": 5}
#: Numbers of hotspots of the trajectory figure (paper Fig. 4); the nearest N run is used.
TRAJECTORY_SIZES = (20, 50)


def default_cache_dir() -> Path:
    """``$UAVAI_CACHE_DIR``, else ``$XDG_CACHE_HOME/uavai``, else ``~/.cache/uavai``."""
    if os.environ.get("UAVAI_CACHE_DIR"):
        return Path(os.environ["UAVAI_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "uavai"


@dataclass(frozen=True)
class ReproduceConfig:
    """Every parameter of a reproduction (the defaults are the paper's; :meth:`quick` the small one)."""

    examples: int = FULL["examples"]
    hotspots: tuple[int, ...] = FULL["hotspots"]
    instances: int = FULL["instances"]
    seed: int = 0
    methods: tuple[str, ...] = PAPER_METHODS
    scenario: ScenarioParams = field(default_factory=ScenarioParams)

    def __post_init__(self) -> None:
        check_int("examples:", self.examples, 1, hi=MAX_EXAMPLES)
        object.__setattr__(self, "hotspots", tuple(self.hotspots))
        object.__setattr__(self, "methods", tuple(self.methods))
        self.experiment  # noqa: B018 - validates N, instances, seed and methods

    @classmethod
    def quick(cls, **overrides: Any) -> ReproduceConfig:
        return cls(**{**QUICK, **{k: v for k, v in overrides.items() if v is not None}})

    @classmethod
    def full(cls, **overrides: Any) -> ReproduceConfig:
        return cls(**{**FULL, **{k: v for k, v in overrides.items() if v is not None}})

    @property
    def experiment(self) -> ExperimentConfig:
        return ExperimentConfig(self.hotspots, self.instances, self.seed, self.methods, self.scenario)

    @property
    def needs_model(self) -> bool:
        """True when a method declares it needs the world model (docs/plugins.md)."""
        from uavai.planners import planner_info

        return any(planner_info(m).needs_model for m in self.experiment.methods)

    def model_key(self) -> dict[str, Any]:
        """Everything that shapes the trained model (the training code's own digest included)."""
        return {"uavai": __version__, "code": training_code_digest(), "examples": self.examples,
                "seed": self.seed,
                "scenario": self.scenario.to_dict(), "uav": UAVParams().to_dict(),
                "channel": ChannelParams().to_dict(), "weights": TSPWPParams().to_dict()}

    def to_dict(self) -> dict[str, Any]:
        return {"examples": self.examples, **self.experiment.to_dict()}


def config_from_run(path: str | os.PathLike) -> ReproduceConfig:
    """The configuration recorded in a reproduction's ``run.json`` (its ``run`` section), to run it again."""
    from uavai.errors import ParameterError

    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UavaiError(f"--config {p}: no such file") from None
    except IsADirectoryError:
        raise UavaiError(f"--config {p}: is a folder, expected the run.json of a reproduction") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise UavaiError(f"--config {p}: not a readable JSON file ({exc})") from None
    run = data.get("run") if isinstance(data, dict) else None
    if not isinstance(run, dict):
        raise UavaiError(f"--config {p}: expected the run.json of a reproduction (an object with a 'run' "
                         "section)")
    from dataclasses import fields

    known = {f.name for f in fields(ReproduceConfig)}
    unknown = sorted(set(run) - known)
    if unknown:
        raise UavaiError(f"--config {p}: run.{unknown[0]}: unknown key; expected some of "
                         f"{', '.join(sorted(known))}")
    try:
        values = dict(run)
        values["scenario"] = ScenarioParams.from_dict(run.get("scenario"), "run.scenario")
        for key in ("hotspots", "methods"):
            if key in values:
                if not isinstance(values[key], list | tuple):
                    raise ParameterError(f"run.{key}: expected a list, got {values[key]!r}")
                values[key] = tuple(values[key])
        return ReproduceConfig(**values)
    except (ParameterError, TypeError) as exc:
        raise UavaiError(f"--config {p}: {exc}") from None


# --------------------------------------------------------------------------- the model

#: Modules whose code shapes a trained model: a change in any of them makes a new cache entry.
TRAINING_MODULES = ("uavai.network.channel", "uavai.network.scenario", "uavai.routing.problem",
                    "uavai.routing.solvers.exact", "uavai.routing.kernels.held_karp",
                    "uavai.learning.demonstrations", "uavai.learning.dictionary",
                    "uavai.learning.world_model", "uavai.learning.kalman", "uavai.learning.qlearning",
                    "uavai.learning.filtering", "uavai.learning.surprise", "uavai.network.maps",
                    "uavai.learning.posterior",
                    "uavai.archive", "uavai.learning.model_io", "uavai.learning.training",
                    "uavai.experiments.reproduce")


def package_digest() -> str:
    """SHA-256 (16 hex digits) of every Python source file of the installed ``uavai`` package."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


#: Modules whose code shapes the city section's models too: the zones, the flights around them.
CITY_MODULES = (*TRAINING_MODULES, "uavai.network.airspace", "uavai.network.city", "uavai.experiments.zoned",
                "uavai.experiments.city_learning")


def training_code_digest(modules: tuple[str, ...] = TRAINING_MODULES) -> str:
    """SHA-256 (16 hex digits) of the source of ``modules`` (default :data:`TRAINING_MODULES`; missing
    ones skipped)."""
    import importlib.util

    h = hashlib.sha256()
    for name in modules:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            continue
        h.update(name.encode())
        h.update(Path(spec.origin).read_bytes())
    return h.hexdigest()[:16]

def ensure_model(config: ReproduceConfig, cache_dir: str | os.PathLike, *, workers: int | None = None,
                 progress: bool = True, log: Callable[[str], None] = lambda s: None,
                 executor: Executor | None = None) -> tuple[Path, bool]:
    """The cached model file of ``config`` (trained now when missing or unreadable); (path, trained).
    ``executor``: where the demonstrations are solved (else ``workers`` processes of their own)."""
    from uavai.errors import ModelFileError
    from uavai.learning.model_io import load_model

    key = config.model_key()
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    path = Path(cache_dir) / f"model-{digest}.npz"
    if path.exists():
        try:
            load_model(path)
            log(f"model: cached {path}")
            return path, False
        except ModelFileError as exc:
            log(f"model: cache entry unreadable ({exc}); training again")
    log(f"model: training on {config.examples} demonstrations (seed {config.seed}) -> {path}")
    from uavai.learning.training import train_model

    train_model(path, config.examples, config.seed, workers=workers, cache_dir=cache_dir,
                scenario=config.scenario, progress=progress, meta={"trained_by": "uavai reproduce"},
                executor=executor)
    return path, True


# --------------------------------------------------------------------------- outputs

def _learning_curve(model_path: Path | None, out_dir: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """Write ``ql_learning_curve.csv`` from the model's Q-table section; return (episode, columns)."""
    if model_path is None:
        return None
    from uavai.learning.model_io import load_model
    from uavai.learning.qlearning import CURVE_COLUMNS, QTable

    section = load_model(model_path).extra.get("qtable")
    if section is None:
        return None
    curve = QTable.from_arrays(section).curve
    episodes = np.arange(1, len(curve) + 1)
    with atomic_write(out_dir / "ql_learning_curve.csv", "w", encoding="utf-8", newline="") as fh:
        fh.write("episode," + ",".join(CURVE_COLUMNS) + "\n")
        for e, row in zip(episodes, curve, strict=True):
            fh.write(f"{e}," + ",".join(repr(float(x)) for x in row) + "\n")
    return episodes, curve


def read_learning_curve(path: str | os.PathLike) -> tuple[list[str], np.ndarray]:
    """(column names, values) of ``ql_learning_curve.csv``."""
    text = Path(path).read_text(encoding="utf-8").splitlines()
    header = text[0].split(",")
    data = np.array([[float(x) for x in line.split(",")] for line in text[1:] if line], dtype=float)
    return header, data.reshape(-1, len(header))


def write_figures(rows: Sequence[dict], config: ReproduceConfig, out_dir: Path,
                  has_curve: bool) -> list[tuple[str, str]]:
    """Draw every figure from ``rows`` (and the learning-curve CSV); return (caption, file name)."""
    from uavai.experiments.figures import (
        learning_curve_figure,
        nearest_sizes,
        performance_figure,
        save_png,
        similarity_figure,
        sum_rates_coincide,
        trajectory_figure,
    )

    exp = config.experiment
    methods = exp.methods
    figs = []
    compare = ([m for m in ("ain", "ain-paper", "ql") if m in methods]
               or [m for m in methods if m != REFERENCE][:2])
    sizes = nearest_sizes([r["n_hotspots"] for r in rows], TRAJECTORY_SIZES)
    save_png(trajectory_figure(rows, exp, sizes=sizes, methods=compare), out_dir / "trajectories.png")
    figs.append((f"Fig. 4: trajectories at {' and '.join(map(str, sizes))} hotspots (instance 0), "
                 "each method (solid) against the TSPWP optimizer (dashed)", "trajectories.png"))
    save_png(performance_figure(rows, methods), out_dir / "sum_rate_completion.png")
    caption5 = "Fig. 5: total sum-rate and completion time against N (mean ± one standard deviation)"
    if sum_rates_coincide(rows):
        caption5 += ("; every method serves every hotspot, so the sum-rate curves of (a) coincide (the "
                     "total sum-rate does not depend on the visiting order)")
    figs.append((caption5, "sum_rate_completion.png"))
    if any(m != REFERENCE for m in methods):
        save_png(similarity_figure(rows, methods), out_dir / "similarity.png")
        figs.append(("Fig. 6: similarity of each method's word to the optimizer's (mean ± std)",
                     "similarity.png"))
    if has_curve:
        header, data = read_learning_curve(out_dir / "ql_learning_curve.csv")
        col = header.index("match_share") if "match_share" in header else 1
        eps = data[:, header.index("epsilon")] if "epsilon" in header else None
        fig = learning_curve_figure(data[:, 0], data[:, col], ylabel="share of the optimizer's transitions",
                                    window=max(10, len(data) // 50), epsilon=eps)
        save_png(fig, out_dir / "ql_learning_curve.png")
        figs.append(("modified-QL learning curve: share of the optimizer's transitions per training episode",
                     "ql_learning_curve.png"))
    return figs


#: The dynamic-mission experiment's sizes (docs/reproduce.md): these N when the run has them, else its
#: largest N, with at most this many instances per N.
DYNAMIC_HOTSPOTS = (20, 50, 100)
DYNAMIC_INSTANCES = 10


def dynamic_config(config: ReproduceConfig) -> Any:
    """The :class:`~uavai.experiments.dynamic.DynamicConfig` of a reproduction."""
    try:
        from uavai.experiments.dynamic import DynamicConfig
    except ImportError:
        return None
    ns = tuple(n for n in DYNAMIC_HOTSPOTS if n in config.hotspots) or (max(config.hotspots),)
    return DynamicConfig(hotspots=ns, instances=min(config.instances, DYNAMIC_INSTANCES), seed=config.seed,
                         methods=config.experiment.methods, scenario=config.scenario)


def _read_dynamic(path: Path, columns: Sequence[str], expected: int) -> list[dict] | None:
    """The rows of a complete ``dynamic.csv`` of this run (numbers parsed), else None."""
    if not path.exists():
        return None

    def parse(text: str) -> Any:
        if text == "":
            return math.nan
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    with open(path, encoding="utf-8", newline="") as fh:
        table = list(csv.reader(fh))
    if not table or tuple(table[0]) != tuple(columns) or len(table) - 1 != expected:
        return None
    return [{c: (v if c == "replan_ms_events" or c == "method" else parse(v))
             for c, v in zip(columns, line, strict=True)} for line in table[1:]]


def _run_dynamic(dcfg: Any, model_path: Path | None, workers: int, progress: bool, total: int,
                 executor: Executor | None = None) -> list[dict]:
    from tqdm import tqdm

    from uavai.experiments import dynamic
    from uavai.workers import worker_pool

    with tqdm(total=total, desc="dynamic missions", unit="inst", disable=not progress or None,
              file=sys.stderr) as bar:
        path = str(model_path) if model_path is not None else None
        if executor is not None:
            return dynamic.run_dynamic(dcfg, path, executor=executor, on_rows=lambda r: bar.update(1))
        if workers > 1:
            with worker_pool(workers) as pool:
                return dynamic.run_dynamic(dcfg, path, executor=pool, on_rows=lambda r: bar.update(1))
        return dynamic.run_dynamic(dcfg, path, on_rows=lambda r: bar.update(1))


def dynamic_section(out_dir: Path, config: ReproduceConfig, model_path: Path | None, workers: int, *,
                    progress: bool = True, reuse: bool = False,
                    executor: Executor | None = None) -> tuple[str, list[tuple[str, str]]] | None:
    """Run the dynamic-mission experiment (:mod:`uavai.experiments.dynamic`): ``dynamic.csv``,
    ``dynamic.png`` and the report's Markdown; None when this version has no such experiment.
    ``reuse``: a complete
    ``dynamic.csv`` of the same run (same parameters and code) is read back instead of recomputed."""
    dcfg = dynamic_config(config)
    if dcfg is None:
        return None
    from uavai.experiments import dynamic

    total = len(dcfg.hotspots) * dcfg.instances
    expected = total * len(dcfg.methods)
    rows = _read_dynamic(out_dir / "dynamic.csv", dynamic.COLUMNS, expected) if reuse else None
    if rows is None:
        rows = _run_dynamic(dcfg, model_path, workers, progress, total, executor)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(dynamic.COLUMNS)
        for r in rows:
            # a value that does not exist (no replans: no median) is an empty field, never "nan"
            w.writerow([("" if math.isnan(r[c]) else repr(r[c])) if isinstance(r[c], float) else r[c]
                        for c in dynamic.COLUMNS])
        with atomic_write(out_dir / "dynamic.csv", "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
    dynamic.save_dynamic_figure(rows, out_dir / "dynamic.png")
    big = [r for r in rows if r["n_hotspots"] == dcfg.hotspots[-1]]
    a, d, u = (float(np.mean([r[c] for r in big])) if big else 0.0
               for c in ("n_appear", "n_disappear", "n_users"))
    body = (f"Every method flies the same missions (the static instances' scenarios, N = "
            f"{', '.join(map(str, dcfg.hotspots))}, {dcfg.instances} per N) while hotspots appear "
            f"({100 * dcfg.appear_frac:.0f} % of N), disappear ({100 * dcfg.disappear_frac:.0f} %) or change "
            f"users ({100 * dcfg.users_frac:.0f} %) during the flight (at N = {dcfg.hotspots[-1]}: {a:.1f}, "
            f"{d:.1f} and {u:.1f} such events per mission), replanning at each event "
            "(`uavai.experiments.dynamic`). Rows: `dynamic.csv`.\n\n"
            + dynamic.dynamic_table(rows))
    return body, [("Dynamic missions: completion time, hotspots served and replanning time per event "
                   "against N", "dynamic.png")]


def world_model_sections(out: Path, config: ReproduceConfig, rows: Sequence[dict], model_path: Path | None,
                         cache: Path, workers: int, *, progress: bool, reuse: bool,
                         log: Callable[[str], None], executor: Executor | None = None
                         ) -> list[tuple[str, str]]:
    """The report's sections on the world model: similarity in both normalisations, the ablation
    (:mod:`uavai.experiments.ablation`) and the deadline experiment (:mod:`uavai.experiments.deadline`)."""
    from dataclasses import replace

    from uavai.experiments.ablation import ablation_section, similarity_section
    from uavai.experiments.deadline import deadline_section

    out_sections = [("Similarity to the optimizer's word, both normalisations", similarity_section(rows))]
    if model_path is None:
        return out_sections
    one_demo, _ = ensure_model(replace(config, examples=1), cache, workers=1, progress=False, log=log)
    models = {"trained": str(model_path), "1-demo": str(one_demo)}
    out_sections.append(("World-model ablation (static instances)", ablation_section(rows, config.experiment,
                                                                                    models)))
    body, figs = deadline_section(out, config, models, workers, progress=progress, reuse=reuse,
                                  executor=executor)
    body += "".join(f"\n\n![{c}]({p})\n\n*{c}*" for c, p in figs)
    out_sections.append(("Deadlines under uncertainty: hidden demand, filtering, abnormality", body))
    from uavai.experiments.learning import learning_section

    body, figs = learning_section(out, config, cache, workers, progress=progress, reuse=reuse,
                                  executor=executor)
    body += "".join(f"\n\n![{c}]({p})\n\n*{c}*" for c, p in figs)
    out_sections.append(("A world worth learning: the value of the learned world model", body))
    from uavai.experiments.adaptation import adaptation_section

    body, figs = adaptation_section(out, config, cache, reuse=reuse)
    body += "".join(f"\n\n![{c}]({p})\n\n*{c}*" for c, p in figs)
    out_sections.append(("Adaptation: demonstrations and flights learned", body))
    from uavai.experiments.busy_hours import busy_section

    body, _ = busy_section(out, config, cache)
    out_sections.append(("Busy hours: where the order of visits matters", body))
    from uavai.experiments.city_learning import city_section

    body, _ = city_section(out, config, cache, code=training_code_digest(CITY_MODULES))
    out_sections.append(("Learning in the city: do learned edge times help?", body))
    return out_sections


def _deadline_parameters(config: ReproduceConfig) -> dict[str, Any]:
    """The deadline experiment's configuration and the in-flight filter's constants, for the report."""
    from uavai.experiments.deadline import reproduce_config
    from uavai.learning.filtering import DEFAULT_QUANTILE, IN_FLIGHT_OBS_NOISE
    from uavai.mission.belief import REPLAN_KICKS, REPLAN_ROUND_DIVISOR

    return {**reproduce_config(config).to_dict(), "in_flight_obs_noise": IN_FLIGHT_OBS_NOISE,
            "abnormality_quantile": DEFAULT_QUANTILE, "optimizer_replan_kicks_per_hotspot": REPLAN_KICKS,
            "optimizer_replan_warm_start": True, "optimizer_replan_round_divisor": REPLAN_ROUND_DIVISOR}


def _learning_parameters(config: ReproduceConfig) -> dict[str, Any]:
    """The value-of-learning experiment's configuration, for the report."""
    from uavai.experiments.learning import reproduce_config as learning_config

    d = learning_config(config).to_dict()
    d.pop("scenario", None)
    return d


def git_state() -> dict[str, Any] | None:
    """The commit of the source tree and whether it has uncommitted changes (None outside git)."""
    import subprocess

    root = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "."], cwd=root, capture_output=True,
                               text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": head, "uncommitted_changes_in_package": bool(dirty)}


def parameters(config: ReproduceConfig, model_path: Path | None, workers: int) -> dict[str, Any]:
    """Every parameter of the run, for ``run.json`` and the report."""
    from uavai.learning.qlearning import QLearningParams

    return {
        "run": config.to_dict(),
        "scenario": config.scenario.to_dict(), "uav": UAVParams().to_dict(),
        "channel": ChannelParams().to_dict(), "tspwp": TSPWPParams().to_dict(),
        "optimizer": {"solver": "default", "seed": "per instance (planner seed)"},
        "qlearning": QLearningParams().to_dict(),
        "dynamic": dyn.to_dict() if (dyn := dynamic_config(config)) is not None else None,
        "deadline": _deadline_parameters(config),
        "learning": _learning_parameters(config),
        "model": {"file": str(model_path) if model_path else None, "key": config.model_key()},
        "code": {"package_digest": package_digest(), "git": git_state()},
        "machine": {"workers": workers, "cpus": os.cpu_count(), "python": platform.python_version(),
                    "numpy": np.__version__, "platform": platform.platform(),
                    "numpy_float64_loops": numpy_loops()},
    }


def numpy_loops() -> dict[str, str] | None:
    """The instruction set of NumPy's float64 loop for each transcendental function the channel model
    and the planners use (NumPy >= 2 picks it by the CPU: AVX-512 loops differ from the others in the
    last bit of some values, which can flip a tie between two routes; docs/reproduce.md)."""
    try:
        from numpy.lib.introspect import opt_func_info
    except ImportError:                  # NumPy < 2
        return None
    info = opt_func_info(func_name="^(exp|log|log10|log2|power|sqrt)$", signature="float64")
    return {name: str(next(iter(sigs.values()))["current"]) for name, sigs in sorted(info.items()) if sigs}


def reproduce(out_dir: str | os.PathLike, config: ReproduceConfig, *, workers: int | None = None,
              cache_dir: str | os.PathLike | None = None, progress: bool = True,
              command: str = "uavai reproduce", log: Callable[[str], None] | None = None) -> Path:
    """Run the whole evaluation into ``out_dir``; return the report's path. Resumes a stopped run."""
    log = log or (lambda s: print(s, file=sys.stderr))
    workers = workers or min(os.cpu_count() or 1, MAX_WORKERS)
    check_int("workers:", workers, 1, hi=MAX_WORKERS)
    if not os.fspath(out_dir):
        raise UavaiError("--out: expected a folder name, got ''")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UavaiError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UavaiError(f"--out {out}: cannot make the folder: {exc.strerror or exc}") from None
    remove_stale_temporaries(out)
    checked = _check_folder(out, config)
    start = time.perf_counter()
    load_kernels(config, workers)
    timings = {"kernels": time.perf_counter() - start}
    if workers == 1:
        return _reproduce(out, config, workers, cache_dir, progress, command, log, None, start, timings,
                          checked)
    from uavai.workers import worker_pool

    # one pool for every stage: its processes start, import and load the compiled kernels once (and
    # when they are forked, they inherit the kernels loaded above instead of loading them again)
    with worker_pool(workers) as pool:
        return _reproduce(out, config, workers, cache_dir, progress, command, log, pool, start, timings,
                          checked)


def _check_folder(out: Path, config: ReproduceConfig) -> tuple[dict[str, Any], bool]:
    """(what ``run.json`` must hold, whether this resumes a run in ``out``); a folder of another run
    is refused."""
    run_json = out / "run.json"
    wanted = {"run": config.to_dict(), "model": config.model_key(), "code": package_digest()}
    resumed = False
    if run_json.exists() and (out / "results.csv").exists():
        try:
            before = json.loads(run_json.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as exc:
            raise UavaiError(f"{run_json}: unreadable ({type(exc).__name__}); remove it or use another --out"
                             ) from None
        if not isinstance(before, dict):
            raise UavaiError(f"{run_json}: expected a JSON object, got {type(before).__name__}; remove it or"
                             " use another --out")
        if {k: before.get(k) for k in wanted} != wanted:
            raise UavaiError(f"{out} holds a run with other parameters or another version of the code (see "
                             f"{run_json}); use another --out or remove that folder")
        resumed = True
    return wanted, resumed


def load_kernels(config: ReproduceConfig, workers: int | None = None) -> list[str]:
    """Load (or compile) in this process the numba kernels that every stage uses: the optimizer's (it
    is the reference of every instance) and, when a method needs the world model, the active-inference
    insertion and local search, the in-flight filter's and the fleet's. This process needs them too
    (the ablation and the fleet run here), and the workers forked after it inherit them. On a fresh
    install they compile in up to ``workers`` processes at once (:func:`uavai.jit.load_all`); returns
    the warm-ups compiled so."""
    from uavai.jit import load_all

    return load_all(kernel_warm_ups(config), processes=workers)


def kernel_warm_ups(config: ReproduceConfig) -> list[Any]:
    """:func:`load_kernels`' warm-ups (:class:`uavai.jit.WarmUp`), with their compiling's CPU on an
    empty cache (docs/lab/2026-12-25-first-run-2.md) and the warm-ups whose kernels each one calls:
    the local search (``ils``, after its prize-collecting steps, ``moves``) is called by the prize
    search, active inference's tours and the fleet's routes, so it compiles first; the rest is
    independent of it and of each other."""
    from uavai.jit import WarmUp
    from uavai.routing import warm_up

    steps = [WarmUp("ils", lambda: warm_up("ils"), 14.0, ("moves",)),
             WarmUp("moves", _warm_moves, 5.0),
             WarmUp("exact", lambda: warm_up("exact"), 1.2),
             WarmUp("prize", lambda: warm_up("default", budget=True), 11.0, ("ils", "exact"))]
    if config.needs_model:
        from uavai.planners import active_inference

        steps += [WarmUp("insertion", active_inference.warm_up_insertion, 7.0),
                  WarmUp("active inference", active_inference.warm_up, 1.0, ("ils", "insertion")),
                  WarmUp("filter", _warm_filter, 2.6),  # the deadline experiment's in-flight belief
                  WarmUp("full tables", active_inference.warm_up_full_tables, 3.6)]  # the city's ain
    if any(m in FLEET_WARM_METHODS for m in config.experiment.methods):
        steps.append(WarmUp("fleet", _warm_fleet, 7.4, ("ils", "exact")))   # the fleet experiment's
    return steps


#: Methods whose fleet planner runs the fleet optimizer's kernels (the fleet experiment).
FLEET_WARM_METHODS = ("optimizer", "ain", "ql")


def _warm_moves() -> None:
    """The ``ils`` solver's prize-collecting steps (budget, drop, add, swap: their kernels) on a tiny
    route, without the tour's local search (compiled apart from it on a fresh install)."""
    from uavai.routing import Problem
    from uavai.routing.prize.step import prize_collect

    rng = np.random.default_rng(0)
    for start in (None, np.array([10.0, 10.0])):
        hotspots = rng.uniform(0, 1000, (16, 2))
        prize_collect(Problem(np.full(2, 500.0), hotspots, np.full(16, 50.0), np.ones(16), start=start),
                      np.arange(16))


def _warm_filter() -> None:
    """Run the in-flight Kalman filter's kernels once (filtered and open loop), so that the workers
    forked after this inherit them instead of each compiling them on a fresh install."""
    from types import SimpleNamespace

    import numpy as np

    from uavai.learning.filtering import InFlightFilter

    for filtering in (True, False):
        f = InFlightFilter(SimpleNamespace(scale=np.ones(2)), filtering=filtering)   # type: ignore[arg-type]
        f.observe("h", np.array([0.5, 0.5]), 1e-3 * np.eye(2), 1.0, 1.0, 1.0)


def _warm_fleet() -> None:
    """Solve a small fleet problem exactly and a larger one with the fleet search (as the fleet
    experiment's warm-up, :func:`uavai.experiments.fleet._warm_up`, would in every worker)."""
    from uavai.network.fleet import Fleet
    from uavai.network.scenario import random_scenario
    from uavai.routing import FleetProblem, solve_fleet

    for n, k in ((8, 2), (14, 3)):
        s = random_scenario(n, 0, which="test")
        solve_fleet(FleetProblem.from_scenario(s, Fleet.shared(s.depot, k)), "default", seed=0)


def _reproduce(out: Path, config: ReproduceConfig, workers: int, cache_dir: str | os.PathLike | None,
               progress: bool, command: str, log: Callable[[str], None], pool: Executor | None,
               start: float, timings: dict[str, float], checked: tuple[dict[str, Any], bool]) -> Path:
    """:func:`reproduce` once ``out`` is checked and the kernels are loaded, every stage's tasks on
    ``pool`` (None: serially here); ``start``: when the run began, ``timings``: the stages' seconds
    so far, ``checked``: :func:`_check_folder`'s answer."""
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    run_json = out / "run.json"
    wanted, resumed = checked
    model_path = None
    if config.needs_model:
        model_path, trained = ensure_model(config, cache, workers=workers, progress=progress, log=log,
                                           executor=pool)
        timings["model (trained)" if trained else "model (cached)"] = time.perf_counter() - start
    params = parameters(config, model_path, workers)
    write_json(run_json, {**wanted, "parameters": params})

    from tqdm import tqdm

    total_instances = len(config.hotspots) * config.instances
    with tqdm(total=total_instances, desc="instances", unit="inst", disable=not progress or None,
              file=sys.stderr) as bar:
        def tick(done: int, total: int) -> None:
            bar.n = done
            bar.refresh()

        t0 = time.perf_counter()
        rows = run_experiment(config.experiment, out / "results.csv", model_path=model_path,
                              workers=workers, executor=pool, progress=tick)
        timings["static experiment"] = time.perf_counter() - t0
    rows = read_results(out / "results.csv")           # figures and report from the data on disk
    from uavai.experiments.tables import experiment_columns, write_rows_parquet

    write_rows_parquet(out / "results.parquet", experiment_columns("static"), rows)
    wanted_keys = {(n, i) for n in config.hotspots for i in range(config.instances)}
    rows = [r for r in rows if (r["n_hotspots"], r["instance"]) in wanted_keys
            and r["method"] in config.experiment.methods]
    has_curve = _learning_curve(model_path, out) is not None
    figs = write_figures(rows, config, out, has_curve)
    sections = []
    t0 = time.perf_counter()
    dyn = dynamic_section(out, config, model_path, workers, progress=progress, reuse=resumed, executor=pool)
    timings["dynamic experiment"] = time.perf_counter() - t0
    if dyn is None:
        sections.append(("Dynamic missions", "Not run: this version has no dynamic-mission experiment "
                         "(`uavai.experiments.dynamic`)."))
    else:
        body, dyn_figs = dyn
        body += "".join(f"\n\n![{c}]({p})\n\n*{c}*" for c, p in dyn_figs)
        sections.append(("Dynamic missions", body))
    t0 = time.perf_counter()
    sections += world_model_sections(out, config, rows, model_path, cache, workers, progress=progress,
                                     reuse=resumed, log=log, executor=pool)
    timings["world-model experiments"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    from uavai.experiments.fleet import fleet_config, fleet_section

    fleet = fleet_section(out, fleet_config(config.hotspots, config.instances, config.seed,
                                            config.experiment.methods, config.scenario), model_path,
                          executor=pool)
    timings["fleet experiment"] = time.perf_counter() - t0
    if fleet is not None:
        body, fleet_figs = fleet
        body += "".join(f"\n\n![{c}]({p})\n\n*{c}*" for c, p in fleet_figs)
        sections.append(("A fleet of UAVs", body))
    from uavai.experiments.energy import energy_figure, energy_section
    from uavai.experiments.figures import save_png

    save_png(energy_figure(rows, config.experiment.methods), out / "energy.png")
    caption = "Energy of flight and hover against N (a) and the share of hover in it (b), mean ± one std"
    sections.append(("Energy of flight and hover", energy_section(rows, config.experiment.methods)
                     + f"\n\n![{caption}](energy.png)\n\n*{caption}*"))
    from uavai.experiments.report import build_report

    text = build_report(rows, methods=config.experiment.methods, parameters=params, figures=figs,
                        sections=sections, command=command, elapsed_s=time.perf_counter() - start,
                        workers=workers, timings=timings,
                        test_map_size=config.scenario.n_train_hotspots + config.scenario.n_new_hotspots)
    with atomic_write(out / "report.md", "w", encoding="utf-8") as fh:
        fh.write(text)
    return out / "report.md"
