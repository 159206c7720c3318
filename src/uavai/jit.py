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

Constants in calls. numba compiles a kernel called by another kernel for the caller's argument
types as they are, literal values included: ``f(x, -1, True)`` in a kernel is a specialisation of
``f`` of its own (and of its whole call tree). :func:`njit` has such calls compile for the types
alone (``types.unliteral``), the signature a call from Python compiles anyway; the same code runs.

Compiling, said once. A command that has to compile kernels (numba's cache empty: a fresh install, or
a changed source file) says so on stderr once, ``compiling kernels, once per install: ~N s``
(:func:`announce_compiling`, through numba's event API, the ``numba:compile`` event).

What this depends on in numba. Documented: ``numba.njit``, ``cache=True``, ``numba.core.event``,
``numba.extending.overload``, the ``NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING`` setting (set before numba
is imported unless the user set it: numba's typing raises and catches errors by the thousand while it
compiles, and colouring each message wrapped the process's streams every time). Not documented:
``numba.core.caching.FunctionCache`` (its ``_load_overload`` and ``_guard_against_spurious_io_errors``),
``numba.core.runtime.rtsys`` and the dispatcher's ``get_call_template(args, kws)``. On a numba release
not in :data:`TESTED_NUMBA` (or one without those names) neither the fast loading nor the literal-free
calls are used: kernels compile and load as numba does by default, slower on a fresh install (more
specialisations) and by about 0.5 s per process when loading, with the same results.

Interpreted kernels. Importing numba and loading kernels costs about 0.4 s per process, compiling them
on a fresh install 10-15 s; a one-off solve of a few dozen hotspots needs tens of milliseconds of the
kernels' work. :func:`interpret` (called by the command line for such a command, before any kernel
module is imported) makes :func:`njit` return the Python function itself: the same code, run by the
interpreter, numba never imported. The environment variable ``UAVAI_KERNELS`` overrides the choice:
``compile`` never interprets, ``interpret`` always does.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import Any

#: numba releases (major, minor) whose cache loading this module was tested with.
TESTED_NUMBA = ((0, 68),)

#: ``UAVAI_KERNELS``: ``compile``, ``interpret`` or unset (the command line chooses).
MODE_VARIABLE = "UAVAI_KERNELS"

_compiled = 0                   # kernels made by numba so far in this process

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
                return self._load_overload(sig, target_context)

    return FastLoadCache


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


def njit(*args: Any, **options: Any) -> Any:
    """``numba.njit`` (same arguments); with ``cache=True`` the kernel loads from the cache as the
    module docstring says; while :func:`interpreting`, the function itself."""
    def decorate(fn: Callable) -> Any:
        global _compiled
        if _interpreting:
            return fn
        import numba

        kernel = numba.njit(**options)(fn)
        _compiled += 1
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


def overload(target: Callable, **options: Any) -> Callable[[Callable], Callable]:
    """``numba.extending.overload(target, ...)`` when kernels are compiled; nothing while
    :func:`interpreting` (``target``'s own Python body then runs)."""
    def decorate(impl: Callable) -> Callable:
        if not _interpreting:
            from numba.extending import overload as numba_overload

            numba_overload(target, **options)(impl)
        return impl
    return decorate


__all__ = ["MODE_VARIABLE", "TESTED_NUMBA", "announce_compiling", "fast_loading", "interpret", "interpreting",
           "njit", "overload"]
