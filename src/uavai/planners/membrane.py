"""The membrane between uavai and a plug-in's code (docs/plugins.md, "What a plug-in cannot do").

Every call into a plug-in (its import, its factory, ``plan``, ``replan``, ``plan_fleet``, ``assign``)
goes through :func:`guarded_call`, which

- gives it copies of the arrays it is handed, marked read-only (:func:`frozen_scenario`), so that a
  planner that writes into the scenario (centres, depot, users' demand, the cached rates or service
  times) changes neither the scenario uavai computes the route's distance and times from, nor the next
  call's;
- sends what it prints on standard output to standard error while it runs (``--json`` stays one JSON
  object on stdout): Python's ``sys.stdout`` and, in the main thread, file descriptor 1 itself;
- turns any exception, ``SystemExit`` (``sys.exit`` in plug-in code) and a ``KeyboardInterrupt`` the
  plug-in raised itself (no Ctrl-C arrived) into one :class:`~uavai.planners.base.PlannerError` naming
  the plug-in; a real Ctrl-C still stops the command;
- with ``timeout_s``, stops a call that runs longer (SIGALRM; only in the main thread of a POSIX
  process, where a signal can interrupt Python code and sleeping system calls);

and the values it returns are checked and copied into uavai's own arrays (:func:`route_of`,
:func:`routes_of`). What no in-process membrane can stop: ``os._exit``, a crash of native code, a
loop in native code that never returns to the interpreter (the timeout waits for it), and code that
deliberately goes around Python's protections (``object.__setattr__`` on frozen objects, ``ctypes``).
"""

from __future__ import annotations

import contextlib
import copy
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from uavai.errors import UavaiError
from uavai.planners.base import PlannerError

#: The scenario's cached derived arrays (``functools.cached_property``), copied frozen when present.
_CACHED = ("sum_rate_mbps", "demand_mbit", "service_s", "user_counts")


def frozen(value: Any) -> Any:
    """A read-only copy of an array (other values unchanged)."""
    if isinstance(value, np.ndarray):
        out = value.copy()
        out.flags.writeable = False
        return out
    return value


def frozen_scenario(scenario: Any) -> Any:
    """A copy of a :class:`~uavai.network.scenario.Scenario` whose arrays are read-only copies (its
    cached rates and service times too, so nothing is computed again); anything else as it is."""
    from uavai.network.scenario import Scenario, Users

    if not isinstance(scenario, Scenario):
        return scenario
    out = object.__new__(Scenario)
    u = scenario.users
    users = object.__new__(Users)
    for name in ("xy", "hotspot", "demand_mbit"):
        object.__setattr__(users, name, frozen(getattr(u, name)))
    fields = {"depot": frozen(scenario.depot), "ids": tuple(scenario.ids),
              "centres": frozen(scenario.centres),
              "users": users, "params": copy.copy(scenario.params), "uav": copy.copy(scenario.uav),
              "channel": copy.copy(scenario.channel), "seed": scenario.seed}
    for name, value in fields.items():
        object.__setattr__(out, name, value)
    for name in _CACHED:
        if name in scenario.__dict__:
            out.__dict__[name] = frozen(scenario.__dict__[name])
    return out


class _Timeout(BaseException):
    """Raised in a plug-in's call by SIGALRM (a BaseException: ``except Exception`` does not stop it)."""


class _Interrupted:
    """Counts the SIGINTs that arrive while plug-in code runs (main thread only)."""

    count = 0


@contextlib.contextmanager
def _stdout_to_stderr(main: bool) -> Iterator[None]:
    """Standard output goes to standard error: ``sys.stdout`` and, in the main thread when stdout is
    file descriptor 1, the descriptor itself (output of native code or ``os.write(1, ...)``)."""
    saved = None
    if main:
        try:
            real = sys.stdout is sys.__stdout__ and sys.stdout is not None and sys.stdout.fileno() == 1
        except (AttributeError, ValueError, OSError):
            real = False
        if real:
            try:
                sys.stdout.flush()
                saved = os.dup(1)
                os.dup2(2, 1)
            except OSError:
                saved = None
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        if saved is not None:
            try:
                sys.stdout.flush()
            except (OSError, ValueError):
                pass
            os.dup2(saved, 1)
            os.close(saved)


@contextlib.contextmanager
def _signals(main: bool, timeout_s: float | None) -> Iterator[None]:
    """In the main thread: count real SIGINTs (then the previous handler runs), and with
    ``timeout_s`` raise :class:`_Timeout` after that many seconds."""
    if not main:
        yield
        return
    previous = signal.getsignal(signal.SIGINT)

    def on_sigint(signum: int, frame: Any) -> None:
        _Interrupted.count += 1
        if previous == signal.SIG_IGN:
            return
        if callable(previous):
            previous(signum, frame)
        else:
            raise KeyboardInterrupt

    alarm = timeout_s is not None and hasattr(signal, "setitimer")
    try:
        signal.signal(signal.SIGINT, on_sigint)
    except (ValueError, OSError):
        previous = None
    old_alarm = None
    if alarm:
        def on_alarm(signum: int, frame: Any) -> None:
            raise _Timeout

        old_alarm = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, float(timeout_s))
    try:
        yield
    finally:
        if alarm:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, old_alarm if old_alarm is not None else signal.SIG_DFL)
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def guarded_call(method: str, what: str, fn: Callable, *args: Any, timeout_s: float | None = None,
                 message: Callable[[str], str] | None = None, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``, plug-in code of ``method`` doing ``what`` (e.g. ``plan``), behind the
    membrane (module docstring). A :class:`~uavai.errors.UavaiError` it raises keeps its message;
    any other failure is ``planner plug-in 'METHOD': WHAT raised ...`` (``message(did)`` instead of
    ``WHAT did`` when given)."""
    main = threading.current_thread() is threading.main_thread()
    before = _Interrupted.count
    did: str
    try:
        with _stdout_to_stderr(main), _signals(main, timeout_s):
            return fn(*args, **kwargs)
    except UavaiError:
        raise
    except _Timeout:
        did = f"took longer than --plugin-timeout {timeout_s:g} s and was stopped"
    except SystemExit as exc:
        did = (f"called sys.exit({exc.code!r}) (SystemExit; a plug-in must return or raise, not end the "
               "command)")
    except KeyboardInterrupt:
        if _Interrupted.count != before or not main:
            raise                                      # a real Ctrl-C: the command stops
        did = "raised KeyboardInterrupt (no Ctrl-C was pressed)"
    except RecursionError:
        did = "raised RecursionError: maximum recursion depth exceeded"
    except BaseException as exc:                       # GeneratorExit and the like too
        did = f"raised {type(exc).__name__}: {exc}"
    text = message(did) if message is not None else f"{what} {did}"
    raise PlannerError(f"planner plug-in {method!r}: {text}")


def route_of(method: str, what: str, value: Any) -> np.ndarray:
    """A plug-in's returned route as uavai's own int64 array; anything but a 1-D sequence of integer
    hotspot indices is one :class:`PlannerError` naming the plug-in (the indices themselves are
    checked by :func:`uavai.routing.problem.validate_route`)."""
    def bad(why: str) -> PlannerError:
        shown = type(value).__name__ if value is None or isinstance(value, str | bytes | dict) else \
            f"{type(value).__name__} {repr(value)[:60]}"
        return PlannerError(f"planner plug-in {method!r}: {what} returned {shown}; {why}")

    if value is None or isinstance(value, str | bytes | dict | set):
        raise bad("expected a sequence of hotspot indices")
    try:
        arr = np.array(value)
    except (ValueError, TypeError, OverflowError):
        raise bad("expected a sequence of hotspot indices") from None
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.ndim != 1:
        raise bad(f"expected a 1-D sequence of hotspot indices, got shape {arr.shape}")
    if arr.dtype.kind not in "iu":
        raise bad(f"expected integer hotspot indices, got {arr.dtype}")
    if arr.dtype.kind == "u" and arr.max() > np.iinfo(np.int64).max:
        raise bad("an index is out of range")
    return arr.astype(np.int64)


def routes_of(method: str, what: str, value: Any, k: int) -> list[np.ndarray]:
    """A fleet plug-in's K routes as uavai's own arrays (:func:`route_of` each)."""
    if value is None or isinstance(value, str | bytes | dict | set) or not hasattr(value, "__len__"):
        raise PlannerError(f"planner plug-in {method!r}: {what} returned {type(value).__name__}; expected "
                           f"a list of {k} routes (one per UAV)")
    if len(value) != k:
        raise PlannerError(f"planner plug-in {method!r}: {what} returned {len(value)} routes for {k} UAVs")
    return [route_of(method, f"{what} (route {j})", r) for j, r in enumerate(value)]


__all__ = ["frozen", "frozen_scenario", "guarded_call", "route_of", "routes_of"]
