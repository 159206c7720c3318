"""``njit`` for uavai's numba kernels: numba's own, whose on-disk cache loads a kernel without
initialising all of numba first, or, in a short command, the kernel's Python code run as it is
(docs/optimizer.md, "Fixed costs").

Cache loading. Before it reads a cached kernel (``cache=True``), numba initialises its whole CPU
target (``BaseContext.refresh``): it imports and registers every implementation it has (NumPy, linear
algebra through SciPy, typed containers, ...), about 0.4-0.6 s of CPU in every process, although object
code read from the cache needs none of it, only numba's runtime (NRT) and the symbols that the code
links to. The kernels made by :func:`njit` load with just those. A kernel that is not in the cache is
compiled as numba always does (the compiler initialises the target itself), and a numba release this
was not tested with (:data:`TESTED_NUMBA`) loads every kernel numba's way. Results are the same either
way: the same object code runs.

Shipped kernels. Where numba's cache has no entry for a kernel (a fresh install), the cache class
looks it up in the kernels shipped with uavai (:mod:`uavai.shipped`: numba's cache of every
warm-up's kernels, built at release for the architecture's baseline CPU, ``NUMBA_CPU_NAME=generic``)
and, found, loads it from there and writes it into numba's cache under this machine's key; not found,
or not applicable (another numba release, Python version or target; a source file of the kernels
changed; a numba setting that changes its code; ``UAVAI_SHIPPED_KERNELS=off``), the kernel compiles
as numba always does. The same IEEE operations run either way (no kernel uses fast-math): the same
results (tested).

Constants in calls. numba compiles a kernel called by another kernel for the caller's argument
types as they are, literal values included: ``f(x, -1, True)`` in a kernel is a specialisation of
``f`` of its own (and of its whole call tree). :func:`njit` has such calls compile for the types
alone (``types.unliteral``), the signature a call from Python compiles anyway; the same code runs.

Compiling, said once. A command that has to compile kernels (numba's cache empty: a fresh install, or
a changed source file) says so on stderr once, ``compiling kernels, once per install: ~N s``
(:func:`announce_compiling`, through numba's event API, the ``numba:compile`` event).

Compiling in parallel, on a fresh install. :func:`load_all` runs a command's warm-ups (tiny problems
that call its kernels): those whose kernels are all in numba's cache just load them. The others are
compiled in child processes forked from the command, one warm-up at a time per child, up to one child
per core, a warm-up after those whose kernels it calls from Python (its ``after``), so that a child
loads those from the cache instead of compiling them again; then the command loads what the children
wrote. A child ignores Ctrl-C and dies with the command; a Ctrl-C kills and reaps the children. numba's
cache is written under an exclusive lock on its folder (``fcntl.flock``): numba reads a function's index,
adds a signature and writes the index back, so two processes writing two signatures of one function at
once could otherwise number their object code alike and leave the index naming the other one's code.

What this depends on in numba. Documented: ``numba.njit``, ``cache=True``, ``numba.core.event``,
``numba.extending.overload``, the ``NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING`` setting (set before numba
is imported unless the user set it: numba's typing raises and catches errors by the thousand while it
compiles, and colouring each message wrapped the process's streams every time). Not documented:
``numba.core.caching.FunctionCache`` (its ``_load_overload`` and ``_guard_against_spurious_io_errors``),
``numba.core.runtime.rtsys``, the alias hooks of ``numba.core.ir_utils`` (for :func:`borrow`), the
dispatcher's ``get_call_template(args, kws)``, and that numba's cache writes a function's index and
object code as files in one folder (``Cache.cache_path``) and looks the cache up before it compiles
(``load_overload`` returning None on a miss: :func:`load_all`'s probe); for the shipped kernels, the
cache's index format and classes (:mod:`uavai.shipped`), used only on the exact numba release they were
built with. On a numba release not in :data:`TESTED_NUMBA` (or one without those names) neither the fast
loading, the shipped kernels, the literal-free calls nor the parallel compiling are used: kernels
compile (serially) and load as numba does by default, slower on a fresh install (every kernel compiled,
more specialisations, one process) and by about 0.5 s per process when loading, with the same results.

Interpreted kernels. Importing numba and loading kernels costs about 0.4 s per process, compiling them
on a fresh install 10-15 s; a one-off solve of a few dozen hotspots needs tens of milliseconds of the
kernels' work. :func:`interpret` (called by the command line for such a command, before any kernel
module is imported) makes :func:`njit` return the Python function itself: the same code, run by the
interpreter, numba never imported. The environment variable ``UAVAI_KERNELS`` overrides the choice:
``compile`` never interprets, ``interpret`` always does.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

#: numba releases (major, minor) whose cache loading this module was tested with.
TESTED_NUMBA = ((0, 68),)

#: ``UAVAI_KERNELS``: ``compile``, ``interpret`` or unset (the command line chooses).
MODE_VARIABLE = "UAVAI_KERNELS"

_compiled = 0                   # kernels made by numba so far in this process
_sources: set[str] = set()      # the source files of the kernels and overloads made so far
_borrow_registered = False      # the compiled ``borrow`` (:func:`_register_borrow`)

#: numba's ``NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING`` (a documented setting), set before numba is
#: imported unless the user set it: numba's typing raises and catches errors by the thousand while it
#: compiles, and each error's message is coloured through colorama, which wraps and unwraps the
#: process's stdout and stderr every time (about a tenth of a fresh install's compiling; the message
#: of an error that reaches the user is the same, uncoloured).
os.environ.setdefault("NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING", "1")


def _wrap_quietly() -> None:
    """Interpreted kernels compute on numpy's unsigned 64-bit scalars, whose wrap-around (the random
    numbers, splitmix64, are defined modulo 2^64, as compiled code computes them) numpy reports as
    an overflow warning: not an error here, so not reported for uavai's modules."""
    import warnings

    warnings.filterwarnings("ignore", message="overflow encountered in scalar", category=RuntimeWarning,
                            module=r"uavai\.")


_interpreting = os.environ.get(MODE_VARIABLE) == "interpret"
if _interpreting:
    _wrap_quietly()


def interpreting() -> bool:
    """Whether kernels defined from now on run in the interpreter."""
    return _interpreting


def interpret() -> bool:
    """Run the kernels of every kernel module imported from now on in the Python interpreter, unless
    ``UAVAI_KERNELS=compile`` or a kernel was already compiled (a process never mixes the two).
    Returns whether the kernels are interpreted."""
    global _interpreting
    if not _interpreting and _compiled == 0 and os.environ.get(MODE_VARIABLE) != "compile":
        _interpreting = True
        _wrap_quietly()
    return _interpreting


def _numba_release() -> tuple[int, ...]:
    import numba

    parts = []
    for part in numba.__version__.split(".")[:2]:
        digits = "".join(c for c in part if c.isdigit())
        parts.append(int(digits) if digits else -1)
    return tuple(parts)


def _fast_loading_works() -> bool:
    from numba.core.caching import FunctionCache

    return (_numba_release() in TESTED_NUMBA and hasattr(FunctionCache, "_load_overload")
            and hasattr(FunctionCache, "_guard_against_spurious_io_errors"))


_fast_loading: bool | None = None


def fast_loading() -> bool:
    """Whether cached kernels load without numba's full initialisation (imports numba)."""
    global _fast_loading
    if _fast_loading is None:
        _fast_loading = _fast_loading_works()
    return _fast_loading


@functools.cache
def _fast_load_cache_class() -> type:
    """numba's cache class of a kernel, loading without the target's full initialisation (made once,
    when the first kernel is compiled: it subclasses a numba class)."""
    from numba.core.caching import FunctionCache

    class FastLoadCache(FunctionCache):
        def load_overload(self, sig: Any, target_context: Any) -> Any:
            import numba.cpython.hashing  # noqa: F401 - registers the hash-secret symbols code may link to
            from numba.core.runtime import rtsys

            rtsys.initialize(target_context)            # the runtime: allocation, reference counts
            with self._guard_against_spurious_io_errors():
                loaded = self._load_overload(sig, target_context)
            if loaded is None and self._enabled:           # not in numba's cache: shipped with uavai?
                from uavai import shipped

                loaded = shipped.load(self, sig, target_context, self._seed)
            if loaded is None and _probing:
                raise ColdCache(self._name)
            return loaded

        def save_overload(self, sig: Any, data: Any) -> None:
            with _cache_lock(self.cache_path):
                super().save_overload(sig, data)

        def _seed(self, key: Any, payload: Any) -> None:
            """Write a shipped kernel's ``payload`` into numba's cache under ``key`` (this machine's)."""
            self._impl.locator.ensure_cache_path()
            with _cache_lock(self.cache_path):
                self._cache_file.save(key, payload)

    return FastLoadCache


@contextlib.contextmanager
def _cache_lock(folder: str) -> Iterator[None]:
    """An exclusive lock on numba's cache folder ``folder`` (a lock file in it) while a kernel is
    written: numba reads a function's index, adds the new signature and writes the index back, so
    two processes writing two signatures of one function at once could each number its object code
    the same and leave the index naming the other one's code. Without ``fcntl`` (Windows) or a
    writable folder: no lock (numba's own behaviour)."""
    try:
        import fcntl

        os.makedirs(folder, exist_ok=True)
        fh = open(os.path.join(folder, "uavai-cache.lock"), "a+b")    # held while writing
    except (ImportError, OSError):
        yield
        return
    try:
        fcntl.flock(fh, fcntl.LOCK_EX)
        yield
    finally:
        fh.close()                                   # closing releases the lock


def _compile_unliteral(kernel: Any) -> None:
    """Make ``kernel``, when another kernel calls it, compile for the argument types without their
    literal values: numba's dispatcher compiles a callee for the caller's argument types as they are,
    so a call with a constant (``f(x, -1, True)``) is a specialisation of its own, with the callee's
    whole call tree compiled again (a quarter of a fresh install's compiling, docs/lab/
    2026-12-24-first-run.md). The values are the same at run time, so the results are the same."""
    from numba.core import types

    own = kernel.get_call_template

    def get_call_template(args: Any, kws: Any) -> Any:
        return own(tuple(types.unliteral(a) for a in args), {k: types.unliteral(v) for k, v in kws.items()})

    kernel.get_call_template = get_call_template


_announce_s: float | None = None       # the estimate :func:`announce_compiling` was given
_announced = False                     # said in this process (or in the parent it was forked from)
_listening = False


def announce_compiling(estimate_s: float) -> None:
    """Say once on stderr, when numba first compiles a kernel (a kernel not in its cache) in this
    process, ``compiling kernels, once per install: ~N s`` (N = ``estimate_s``, the command's
    measured compiling on a fresh install). Loading cached kernels says nothing. Worker processes
    forked after the message do not repeat it. Uses numba's event API (``numba.core.event``, the
    ``numba:compile`` event, fired on a cache miss only)."""
    global _announce_s
    _announce_s = float(estimate_s)
    if _compiled:
        _listen()


def _listen() -> None:
    global _listening
    if _listening or _announce_s is None:
        return
    try:
        from numba.core import event
    except ImportError:                                  # pragma: no cover - numba without its event API
        return

    class _FirstCompile(event.Listener):
        def on_start(self, ev: Any) -> None:
            global _announced
            if not _announced:
                _announced = True
                import sys

                print(f"compiling kernels, once per install: ~{_announce_s:.0f} s", file=sys.stderr,
                      flush=True)

        def on_end(self, ev: Any) -> None:
            pass

    event.register("numba:compile", _FirstCompile())
    _listening = True


class ColdCache(BaseException):
    """A kernel was not in numba's cache while :func:`load_all` probed (a BaseException, so that no
    ``except Exception`` of the code between the warm-up and the kernel takes it for an error)."""


_probing = False                       # :func:`load_all` is probing: a cache miss raises ColdCache


@dataclass(frozen=True)
class WarmUp:
    """A warm-up for :func:`load_all`: ``run`` calls kernels on a tiny problem, so that they are
    loaded (or compiled) in the process; ``cost_s``: its compiling's CPU seconds on an empty cache
    (the schedule's weight); ``after``: the warm-ups whose kernels it calls (compiled before it)."""
    name: str
    run: Callable[[], None]
    cost_s: float = 1.0
    after: tuple[str, ...] = ()


def usable_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                               # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _loads(warm_up: WarmUp) -> bool:
    """Run ``warm_up`` while probing: True if every kernel it ran was in numba's cache (and is now
    loaded here), False at its first kernel that is not (nothing compiled)."""
    global _probing
    _probing = True
    try:
        warm_up.run()
        return True
    except ColdCache:
        return False
    finally:
        _probing = False


def load_all(warm_ups: Sequence[WarmUp], processes: int | None = None) -> list[str]:
    """Run every warm-up of ``warm_ups`` in this process (in order). A warm-up whose kernels are all
    in numba's cache loads them and compiles nothing (a warm run costs what the warm-ups alone cost).
    When some are not (a fresh install, a changed source file), those warm-ups are compiled first in
    child processes forked from this one, up to ``processes`` at once (default: :func:`usable_cores`),
    each writing numba's cache, a warm-up's ``after`` before it; this process then runs them, loading
    what the children wrote (and compiling whatever a child did not write). Says that it compiles
    (:func:`announce_compiling`) once, before the children start. The same object code runs either
    way. Serially, as numba always does, when kernels are interpreted, on a numba release the cache
    loading was not tested with, without ``os.fork`` or with one process. Returns the names of the
    warm-ups compiled in children."""
    procs = usable_cores() if processes is None else processes
    if _interpreting or procs < 2 or not hasattr(os, "fork") or not fast_loading():
        for w in warm_ups:
            w.run()
        return []
    cold = [w for w in warm_ups if not _loads(w)]
    compiled: list[str] = []
    if len(cold) > 1:
        _say_compiling()
        compiled = _compile_in_children(cold, procs)
    for w in cold:
        w.run()
    return compiled


def _say_compiling() -> None:
    """Say now that kernels compile (when :func:`announce_compiling` was asked to), not again in
    this process or in the processes forked from it."""
    global _announced
    if _announce_s is not None and not _announced:
        import sys

        _announced = True
        print(f"compiling kernels, once per install: ~{_announce_s:.0f} s", file=sys.stderr, flush=True)


def _compile_in_children(cold: Sequence[WarmUp], procs: int) -> list[str]:
    """Run ``cold`` in up to ``procs`` child processes forked from this one, each taking the next
    warm-up whose ``after`` are done (the longest chain first, :func:`_ranks`) when it is free; the
    names of those that ended well. The children are forked once numba's compiler is initialised here
    (each would initialise it again) and keep what they compiled for their next warm-ups. On any
    exception here (a Ctrl-C) the children are killed and reaped before it propagates."""
    import multiprocessing
    import threading
    from multiprocessing.connection import wait

    _initialise_compiler()
    context = multiprocessing.get_context("fork")
    # the kernel's parent-death signal fires when the forking *thread* ends: armed from the main one
    main_thread = threading.current_thread() is threading.main_thread()
    names = {w.name for w in cold}
    rank = _ranks(cold)
    pending = list(range(len(cold)))
    done: set[str] = set()
    compiled: list[str] = []
    children: list[tuple[Any, Any]] = []
    busy: dict[Any, int] = {}                       # connection -> the warm-up its child runs
    try:
        for _ in range(min(procs, len(cold))):
            here, there = context.Pipe()
            child = context.Process(target=_child, args=(cold, there, os.getpid(), main_thread),
                                    daemon=True, name="uavai-compile")
            child.start()
            there.close()
            children.append((child, here))
        idle = [here for _, here in children]
        while pending or busy:
            ready = sorted((i for i in pending if all(a in done or a not in names for a in cold[i].after)),
                           key=lambda i: -rank[i])
            while ready and idle:
                i = ready.pop(0)
                conn = idle.pop()
                conn.send(i)
                busy[conn] = i
                pending.remove(i)
            if not busy:                    # ``after`` names a warm-up that never runs: the rest here
                break
            for conn in wait(list(busy)):
                i = busy.pop(conn)
                done.add(cold[i].name)
                try:
                    ok = conn.recv()
                except (EOFError, OSError):           # the child died: the rest of its work here
                    continue
                if ok:
                    compiled.append(cold[i].name)
                idle.append(conn)
        for _, here in children:
            try:
                here.send(None)
            except OSError:
                pass
        for child, _ in children:
            child.join()
    except BaseException:
        for child, _ in children:
            child.kill()
        for child, _ in children:
            child.join()
        raise
    return compiled


def _ranks(warm_ups: Sequence[WarmUp]) -> list[float]:
    """Each warm-up's ``cost_s`` plus the longest chain of warm-ups after it (list scheduling's
    priority: the warm-ups that others wait for first)."""
    memo: dict[str, float] = {}

    def rank(w: WarmUp, seen: frozenset[str]) -> float:
        if w.name not in memo:
            later = [v for v in warm_ups if w.name in v.after and v.name not in seen]
            memo[w.name] = w.cost_s + max((rank(v, seen | {w.name}) for v in later), default=0.0)
        return memo[w.name]

    return [rank(w, frozenset()) for w in warm_ups]


def _initialise_compiler() -> None:
    """Compile a trivial function (not cached): numba initialises its typing and target contexts
    once here, so that the children forked after it inherit them."""
    import numba

    numba.njit(lambda x: x + 1)(1)


def _child(warm_ups: Sequence[WarmUp], conn: Any, parent: int, kernel_signal: bool) -> None:
    """A compiling child: ignores Ctrl-C (the parent's to handle), dies with the parent, runs the
    warm-ups the parent sends (their index; None: exit), answering whether each ended well (numba
    writes what it compiles to its cache); an error is not reported here (the parent compiles
    whatever is missing)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from uavai.workers import die_with_parent

    die_with_parent(parent, kernel_signal)
    while True:
        i = conn.recv()
        if i is None:
            return
        try:
            warm_ups[i].run()
            ok = True
        except Exception:                                # the parent compiles it again
            ok = False
        conn.send(ok)


def njit(*args: Any, **options: Any) -> Any:
    """``numba.njit`` (same arguments); with ``cache=True`` the kernel loads from the cache as the
    module docstring says; while :func:`interpreting`, the function itself."""
    def decorate(fn: Callable) -> Any:
        global _compiled, _borrow_registered
        if _interpreting:
            return fn
        import numba

        if not _borrow_registered:
            _register_borrow()
            _borrow_registered = True
        kernel = numba.njit(**options)(fn)
        _compiled += 1
        _sources.add(fn.__code__.co_filename)
        if not _listening:
            _listen()
        if _numba_release() in TESTED_NUMBA and hasattr(kernel, "get_call_template"):
            _compile_unliteral(kernel)
        if options.get("cache") and fast_loading() and hasattr(kernel, "py_func"):
            kernel._cache = _fast_load_cache_class()(kernel.py_func)
        return kernel

    if args and callable(args[0]) and len(args) == 1 and not options:
        return decorate(args[0])
    if args:
        raise TypeError("uavai.jit.njit: explicit signatures are not used here (kernels compile lazily)")
    return decorate


def borrow(a: Any) -> Any:
    """``a`` itself. In a kernel, for an array: a view of ``a`` without numba's reference count (its
    meminfo pointer null), so that passing it to other kernels and using it in their loops costs no
    atomic increments and decrements (numba's ``NRT_incref`` / ``NRT_decref``, which its reference
    pruning leaves in loops that call functions or branch around an array write: about 60 % of the CPU
    of the TSP search at 100 nodes, measured with ``perf``, docs/optimizer.md, "Reference counts").

    The view must not outlive ``a``: borrow only arrays that a caller holds for the whole call (a
    kernel's own arguments, rebound at its top), never return the view or store it in a container.
    The same loads and stores run: the same results."""
    return a


def _register_borrow() -> None:
    """The compiled ``borrow``: an intrinsic that copies the array's struct with a null meminfo (and
    parent), registered for kernels (numba's documented ``intrinsic`` and ``overload``)."""
    from numba.core import cgutils, types
    from numba.extending import intrinsic
    from numba.extending import overload as numba_overload

    @intrinsic
    def _no_refcount(typingctx: Any, a: Any) -> Any:
        if not isinstance(a, types.Array):
            return None

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            ary = context.make_array(signature.args[0])(context, builder, value=args[0])
            ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
            ary.parent = cgutils.get_null_value(ary.parent.type)
            return ary._getvalue()
        return a(a), codegen

    aliased = _register_borrow_alias()

    @numba_overload(borrow, inline="always")
    def _borrow(a):                      # no annotations: numba compares them with the implementation's
        if isinstance(a, types.Array) and aliased:
            return lambda a: _no_refcount(a)
        return lambda a: a


def _register_borrow_alias() -> bool:
    """Tell numba's dead-code removal that ``borrow(a)`` (and the intrinsic it inlines to) is ``a``:
    it removes a write ``b[i] = x`` to an array ``b`` that is neither used later nor an alias of an
    argument, and a call's result is no alias unless registered (``numba.core.ir_utils``'
    ``alias_func_extensions``, the hook numba's own parallel passes use). Without it, the last write
    to a borrowed array before a kernel returns (``tt = borrow(tt); ...; tt[k] = x``) was dropped.
    Rebinding four or more at once (``a, b, c, d = borrow(a), ...``) goes through a tuple, whose items
    numba does not alias with it either: a tuple of borrowed arrays is made an alias of each.
    Returns False (``borrow`` then returns the array itself, reference counted) where numba lacks
    these hooks."""
    from numba.core import ir, ir_utils

    if not all(hasattr(ir_utils, name) for name in ("alias_func_extensions", "alias_analysis_extensions",
                                                    "_add_alias", "find_callname", "get_definition")):
        return False

    names = {("borrow", __name__), ("_no_refcount", __name__)}

    def alias(lhs: Any, args: Any, alias_map: Any, arg_aliases: Any) -> None:
        if args:
            ir_utils._add_alias(lhs, args[0].name, alias_map, arg_aliases)

    for name in names:
        ir_utils.alias_func_extensions[name] = alias

    def borrowed(func_ir: Any, var: Any) -> bool:
        value = ir_utils.guard(ir_utils.get_definition, func_ir, var)
        return (isinstance(value, ir.Expr) and value.op == "call"
                and ir_utils.guard(ir_utils.find_callname, func_ir, value) in names)

    previous = ir_utils.alias_analysis_extensions.get(ir.Assign)

    def tuple_alias(instr: Any, args: Any, typemap: Any, func_ir: Any, alias_map: Any,
                    arg_aliases: Any) -> None:
        if previous is not None:
            previous(instr, args, typemap, func_ir, alias_map, arg_aliases)
        expr = instr.value
        if not isinstance(expr, ir.Expr):
            return
        if expr.op == "exhaust_iter":              # the unpacking of such a tuple: an alias of it
            expr = ir_utils.guard(ir_utils.get_definition, func_ir, expr.value)
            if not (isinstance(expr, ir.Expr) and expr.op == "build_tuple"):
                return
        if expr.op == "build_tuple":
            for item in expr.items:
                if borrowed(func_ir, item):
                    ir_utils._add_alias(instr.target.name, item.name, alias_map, arg_aliases)

    ir_utils.alias_analysis_extensions[ir.Assign] = tuple_alias
    return True


def kernel_sources() -> list[str]:
    """The source files of every kernel and overload defined so far in this process (sorted)."""
    return sorted(_sources)


def overload(target: Callable, **options: Any) -> Callable[[Callable], Callable]:
    """``numba.extending.overload(target, ...)`` when kernels are compiled; nothing while
    :func:`interpreting` (``target``'s own Python body then runs)."""
    def decorate(impl: Callable) -> Callable:
        if not _interpreting:
            from numba.extending import overload as numba_overload

            numba_overload(target, **options)(impl)
            _sources.add(impl.__code__.co_filename)
        return impl
    return decorate


__all__ = ["MODE_VARIABLE", "TESTED_NUMBA", "ColdCache", "WarmUp", "announce_compiling", "fast_loading",
           "interpret", "interpreting", "kernel_sources", "load_all", "njit", "overload", "usable_cores"]
