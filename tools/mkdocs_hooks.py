"""Build-time steps of the documentation site (``mkdocs build``; hooked in by mkdocs.yml).

- ``reference/python.md`` is generated from the package's public names (``uavai.__all__`` and the
  ``__all__`` of the packages listed in :data:`API_SECTIONS`), so the Python reference cannot drift;
  mkdocstrings renders each from its docstring.
- ``changelog.md`` is the repository's CHANGELOG.md, and ``lab/index.md`` lists the dated lab notes
  of ``docs/lab/`` newest first.
- The gallery's figures are drawn by running each ``examples/gallery_*.py`` at build time; a script
  that fails fails the build.
- A link from a page to a file of the repository outside ``docs/`` (an example script, a benchmark)
  is served as a copy of that file under ``_repo/``; a link to a file that does not exist is a
  warning, which ``--strict`` turns into a failed build.
- Pages that the nav of mkdocs.yml does not name (a new topic page, a new lab note) are appended to
  its "Topics" or "Lab notes" section, so no page is unreachable.
"""

from __future__ import annotations

import logging
import os
import posixpath
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from mkdocs.structure.files import File, Files
from mkdocs.structure.nav import Navigation, Section
from mkdocs.structure.pages import Page

log = logging.getLogger("mkdocs.hooks.uavai")

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT / "src") not in sys.path:   # the site documents the tree it is built from
    sys.path.insert(0, str(ROOT / "src"))
REPO_PREFIX = "_repo"
GALLERY_DIR = "gallery"

#: (title, package, intro, names) of the Python reference after the ``import uavai`` names; names
#: None: the package's ``__all__`` (or, without one, the public names it defines)
API_SECTIONS = [
    ("Maps: `uavai.network.maps`", "uavai.network.maps",
     "Map kinds and sizes for `uavai.random_scenario(..., which=MapSpec(...))` "
     "([your own map](../guide/your-map.md)).", None),
    ("Parameters: `uavai.params`", "uavai.params",
     "The validated parameters of the world; [the model](../model.md) gives each one's source.",
     ["ScenarioParams", "UAVParams", "ChannelParams", "TSPWPParams"]),
    ("Fleets", "uavai.routing",
     "K UAVs: the fleet, its problem, its solvers and its missions ([fleets](../guide/fleets.md)).",
     ["uavai.network.fleet.Fleet", "FleetProblem", "solve_fleet", "FleetSolution",
      "uavai.mission.fleet.simulate_fleet"]),
    ("Reinforcement learning: `uavai.env`", "uavai.env",
     "Importing `uavai.env` registers the Gymnasium environments; `PolicyPlanner` makes a policy a "
     "planner ([reinforcement learning](../guide/reinforcement-learning.md)).", None),
    ("Your own planner: `uavai.planners`", "uavai.planners",
     "The planner protocol, the registry and the decorator of plug-in factories "
     "([your own planner](../guide/your-planner.md)).", None),
    ("Errors: `uavai.errors`", "uavai.errors",
     "Every error uavai raises on bad input is a `UavaiError`; the command line prints it as one "
     "`error:` line and exits with status 2.", None),
]

_LINK = re.compile(r"(\]\()([^)\s#]+)(#[^)\s]*)?(\s+\"[^\"]*\")?\)")
_ROLE = re.compile(r":(?:class|func|mod|data|meth|attr|exc|obj):(?=<code>)")
#: mkdocs-click's "default" cell of an option click leaves unset (a flag, --help, --version)
_UNSET = "<code>Sentinel.UNSET</code>"


def _public(package: str, names: list[str] | None = None) -> list[tuple[str, str]]:
    """(path of the object, the name it is shown under) of ``names`` (a name of ``package``, or a full
    dotted path), by default every name of ``package.__all__``."""
    import importlib

    mod = importlib.import_module(package)
    exports = getattr(mod, "_EXPORTS", None)
    names = names or getattr(mod, "__all__", None)
    if names is None:   # no __all__: what the module itself defines and does not mark private
        names = [n for n, v in vars(mod).items() if getattr(v, "__module__", None) == package]
    out = []
    for name in names:
        if name.startswith("_"):
            continue
        if "." in name:   # a full path: shown as it is
            out.append((name, name))
            continue
        if exports is not None and name in exports:
            out.append((f"{exports[name]}.{name}", f"{package}.{name}"))
            continue
        value = getattr(mod, name)
        home = getattr(value, "__module__", None)
        if not isinstance(home, str) or not home.startswith("uavai") or isinstance(value, (str, int, tuple,
                                                                                            dict, list)):
            home = package   # a constant: documented where the package defines or re-exports it
        out.append((f"{home}.{name}", f"{package}.{name}"))
    return out


def _block(path: str, shown: str) -> list[str]:
    """One mkdocstrings block: the object at ``path`` under the heading ``shown`` (its public name)."""
    return [f"::: {path}", "    options:", "      show_root_heading: true", "      heading_level: 3",
            f'      heading: "{shown}"', f'      toc_label: "{shown}"', ""]


def python_reference() -> str:
    """The Markdown of the Python API page: one mkdocstrings block per public name."""
    lines = ["# Python API", "",
             "Generated at build time from the package's public names (each package's `__all__`) and",
             "rendered from their docstrings; the equations cited are the paper's (Krayani et al.,",
             "ICASSP 2024) and [the model](../model.md) lists every parameter and its source.", "",
             "## `import uavai`", "",
             "The names below load on first use, so `import uavai` stays fast.", ""]
    for path, shown in _public("uavai"):
        if shown != "uavai.__version__":
            lines += _block(path, shown)
    for title, package, intro, names in API_SECTIONS:
        lines += [f"## {title}", "", intro, ""]
        for path, shown in _public(package, names):
            lines += _block(path, shown)
    return "\n".join(lines) + "\n"


def lab_index(docs_dir: Path) -> str:
    """The Markdown of the lab notes' index: every ``docs/lab/*.md`` by date, newest first."""
    notes = sorted((p for p in (docs_dir / "lab").glob("*.md") if p.name != "index.md"), reverse=True)
    lines = ["# Lab notes", "",
             "The history of the measurements: each note is dated and says what was measured, on which",
             "machine, what was tried and what was kept. The guide and the topic pages quote only",
             "today's figures and link here.", ""]
    for note in notes:
        title = next((ln[2:].strip() for ln in note.read_text(encoding="utf-8").splitlines()
                      if ln.startswith("# ")), note.stem)
        lines.append(f"- [{title}]({note.name})")
    if not notes:
        lines.append("(none yet)")
    return "\n".join(lines) + "\n"


def run_gallery(out: Path) -> list[Path]:
    """Run every ``examples/gallery_*.py --out OUT``; return the figures they wrote."""
    scripts = sorted((ROOT / "examples").glob("gallery_*.py"))
    env = dict(os.environ, MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    for script in scripts:
        done = subprocess.run([sys.executable, str(script), "--out", str(out)], cwd=out, env=env,
                              capture_output=True, text=True)
        if done.returncode != 0:
            tail = (done.stderr or done.stdout).strip().splitlines()[-5:]
            raise SystemExit(f"gallery example {script.name} failed (status {done.returncode}): "
                             + " | ".join(tail))
    return sorted(p for p in out.iterdir() if p.suffix in {".png", ".gif", ".svg"})


def _outside_links(page_src: str, text: str, docs_dir: Path) -> list[tuple[str, Path]]:
    """(link as written, repository file) of every relative link of a page that leaves docs/."""
    found = []
    base = (docs_dir / page_src).parent
    for m in _LINK.finditer(text):
        target = m.group(2)
        if "://" in target or target.startswith(("/", "mailto:")):
            continue
        path = Path(os.path.normpath(base / target))
        if not path.is_relative_to(docs_dir) and path.is_relative_to(ROOT):
            found.append((target, path))
    return found


_gallery_tmp: tempfile.TemporaryDirectory | None = None


def on_files(files: Files, config) -> Files:
    global _gallery_tmp
    docs_dir = Path(config["docs_dir"]).resolve()
    files.append(File.generated(config, "reference/python.md", content=python_reference()))
    if files.get_file_from_path("lab/index.md") is None:
        files.append(File.generated(config, "lab/index.md", content=lab_index(docs_dir)))
    changelog = ROOT / "CHANGELOG.md"
    if changelog.exists():
        text = changelog.read_text(encoding="utf-8")
        files.append(File.generated(config, "changelog.md", content=text))
    _gallery_tmp = tempfile.TemporaryDirectory(prefix="uavai-gallery-")
    for fig in run_gallery(Path(_gallery_tmp.name)):
        uri = f"{GALLERY_DIR}/{fig.name}"
        if files.get_file_from_path(uri) is None:
            files.append(File.generated(config, uri, abs_src_path=str(fig)))
    seen = set()
    for file in list(files.documentation_pages()):
        if file.abs_src_path is None:
            continue
        text = Path(file.abs_src_path).read_text(encoding="utf-8")
        for target, path in _outside_links(file.src_uri, text, docs_dir):
            rel = path.relative_to(ROOT).as_posix()
            if rel in seen:
                continue
            seen.add(rel)
            if path.is_file():
                files.append(File.generated(config, f"{REPO_PREFIX}/{rel}", abs_src_path=str(path)))
            else:
                log.warning("Doc file '%s' links to '%s', which is not a file of the repository",
                            file.src_uri, target)
    return files


def on_page_markdown(markdown: str, page: Page, config, files: Files) -> str:
    docs_dir = Path(config["docs_dir"]).resolve()
    if page.file.abs_src_path is None:
        return markdown
    page_dir = posixpath.dirname(page.file.src_uri)

    def repl(m: re.Match) -> str:
        target = m.group(2)
        if "://" in target or target.startswith(("/", "mailto:")):
            return m.group(0)
        path = Path(os.path.normpath(docs_dir / page_dir / target))
        if path.is_relative_to(docs_dir) or not path.is_relative_to(ROOT) or not path.is_file():
            return m.group(0)
        served = f"{REPO_PREFIX}/{path.relative_to(ROOT).as_posix()}"
        new = posixpath.relpath(served, page_dir or ".")
        return f"{m.group(1)}{new}{m.group(3) or ''}{m.group(4) or ''})"

    return _LINK.sub(repl, markdown)


def on_nav(nav: Navigation, config, files: Files) -> Navigation:
    named = {p.file.src_uri for p in nav.pages}
    sections = {s.title: s for s in nav.items if isinstance(s, Section)}
    unnamed = [f for f in files.documentation_pages()
               if f.src_uri not in named and not f.src_uri.startswith(REPO_PREFIX)]
    notes = sorted((f for f in unnamed if f.src_uri.startswith("lab/")), key=lambda f: f.src_uri,
                   reverse=True)
    unnamed = [f for f in unnamed if not f.src_uri.startswith("lab/")] + notes   # lab notes newest first
    for file in unnamed:
        uri = file.src_uri
        where = sections.get("Lab notes" if uri.startswith("lab/") else "Topics")
        if where is None:
            continue
        page = file.page if file.page is not None else Page(None, file, config)
        page.parent = where
        where.children.append(page)
        nav.pages.append(page)
    return nav


def on_page_content(html: str, page: Page, config, files: Files) -> str:
    """Sphinx-style roles of the docstrings (``:class:`X```) shown as the code they name; an option
    without a default shows none."""
    return _ROLE.sub("", html).replace(_UNSET, "")


def on_post_build(config) -> None:
    global _gallery_tmp
    if _gallery_tmp is not None:
        _gallery_tmp.cleanup()
        _gallery_tmp = None
