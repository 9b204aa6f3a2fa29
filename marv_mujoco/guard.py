"""The runner's side of the controller interface: what any controller is given and may return.

Every controller, the paper's included, is called through :class:`Guard`:

- its inputs are read-only: the state's arrays are flagged unwritable where
  the plant senses them (``runner.Plant.sense``, with :func:`read_only`) and
  the configuration's once, at reset, so a controller that writes into them
  raises, and neither the plant, the judge nor the log can be rewritten
  through what it was given;
- its output is checked against the interface (``controllers.interface``):
  ``commands`` with a numeric (2,) ``tractor`` and (4,) ``uav``, a ``memory``,
  and every declared signal, numeric and of the log's shape;
- any exception of ``reset`` or ``step`` (any ``BaseException``:
  ``SystemExit`` and ``GeneratorExit`` too; Ctrl-C is not caught), one raised
  while its output is read (a property, an ``__array__``) and any such output
  become :class:`ControllerError`, one line naming the controller, the call,
  the time and the fault. The runner ends
  the run there with status ``error`` and keeps what was computed.

Non-finite commands are not refused here: they are a run's outcome (the
judge's ``diverged``), not a breach of the interface.
"""

from __future__ import annotations

import dataclasses

import numpy as np

_MISSING = object()
_SCALARS = frozenset((float, int, bool, np.float64, np.bool_, np.int64))
_F64 = np.dtype(np.float64)
_NUMERIC = "biuf"
_COMMANDS = (("tractor", (2,)), ("uav", (4,)))


class ControllerError(Exception):
    """A controller raised, or returned what the interface does not allow (one line)."""


def _one_line(text, limit: int = 200) -> str:
    try:
        text = " ".join(str(text).split())
    except Exception as exc:  # noqa: BLE001 - a user's __str__ may itself fail
        text = f"<unprintable: its __str__ raised {type(exc).__name__}>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def freeze(obj, seen: set | None = None) -> None:
    """Flag every numpy array reachable from `obj` read-only, in place.

    Walks dataclasses, objects' ``__dict__`` and ``__slots__``, tuples, lists
    and dicts; used once per run on a controller's configuration.

    Args:
        obj: the object to walk.
        seen: ids already walked (cycles).
    """
    seen = set() if seen is None else seen
    if id(obj) in seen or isinstance(obj, (str, bytes, int, float, complex, type(None))):
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        obj.flags.writeable = False
        return
    if isinstance(obj, dict):
        children = list(obj.values())
    elif isinstance(obj, (tuple, list, set, frozenset)):
        children = list(obj)
    else:
        children = list(getattr(obj, "__dict__", {}).values())
        for cls in type(obj).__mro__:
            children += [getattr(obj, s) for s in getattr(cls, "__slots__", ())
                         if isinstance(s, str) and hasattr(obj, s)]
        if dataclasses.is_dataclass(obj) and not children:
            children = [getattr(obj, f.name) for f in dataclasses.fields(obj)]
    for child in children:
        freeze(child, seen)


def read_only(state):
    """`state` (``controllers.state.SystemState``) with its arrays flagged read-only, in place.

    The backends and the sensing layer build a state's arrays afresh at every
    instant, so flagging them costs no copy (``scripts/bench_guard.py``).
    """
    m, u = state.marv, state.uav
    try:  # unrolled: setflags is about twice as fast as the flags attribute
        m.psi.setflags(write=False)
        m.psi_rate.setflags(write=False)
        u.pos.setflags(write=False)
        u.vel.setflags(write=False)
    except AttributeError:  # a backend of sequences: flag those that are arrays
        for a in (m.psi, m.psi_rate, u.pos, u.vel):
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
    return state


def _array_problem(value, shape: tuple) -> str | None:
    """Why `value` is not a numeric array of `shape`, or None."""
    if type(value) is np.ndarray:
        a = value
    elif value.__class__ in _SCALARS:
        return None if shape == () else f"is the scalar {value!r}, expected shape {shape}"
    else:
        try:
            a = np.asarray(value)
        except (TypeError, ValueError) as exc:
            return f"= {_one_line(repr(value), 60)} is not numeric ({_one_line(exc, 80)})"
    if a.dtype.kind not in _NUMERIC:
        return f"= {_one_line(repr(value), 60)} is not numeric"
    if a.shape != shape:
        return f"has shape {a.shape}, expected {shape}"
    return None


class Guard:
    """A controller behind the runner's checks (see the module docstring).

    Args:
        controller: any controller (``controllers.interface``).
        shapes: each declared signal's per-row shape, or None where any value
            is logged as is (``TrajectoryLog.signal_shapes``).
    """

    def __init__(self, controller, shapes: dict[str, tuple | None]):
        self.controller = controller
        self.signals = controller.signals
        self.label = f"{getattr(controller, 'name', '?')!r} ({type(controller).__qualname__})"
        self._shapes = tuple((s, shapes.get(s)) for s in sorted(controller.signals))

    def _fail(self, call: str, exc: BaseException) -> ControllerError:
        return ControllerError(f"controller {self.label} {call} raised "
                               f"{type(exc).__name__}: {_one_line(exc)}")

    def reset(self, config):
        """The controller's first memory; `config` is frozen first.

        Raises:
            ControllerError: reset raised.
        """
        freeze(config)
        try:
            return self.controller.reset(config)
        except KeyboardInterrupt:  # Ctrl-C and SIGTERM: the run's interrupt, not a fault
            raise
        except BaseException as exc:  # noqa: BLE001 - any controller's fault, SystemExit too
            raise self._fail("reset", exc) from None

    def step(self, state, memory, config):
        """One checked period of the controller.

        Args:
            state: the measured state, read-only (``runner.Plant.sense``).
            memory: the last output's memory.
            config: the configuration (frozen at reset).

        Raises:
            ControllerError: step raised, or its output breaks the interface.
        """
        try:
            out = self.controller.step(state, memory, config)
        except KeyboardInterrupt:  # Ctrl-C and SIGTERM: the run's interrupt, not a fault
            raise
        except BaseException as exc:  # noqa: BLE001 - any controller's fault, SystemExit too
            raise self._fail(f"step at t = {state.t:.1f} s", exc) from None
        try:  # reading the output runs the controller's code too (properties, __array__)
            problem = self._problem(out)
        except Exception as exc:  # noqa: BLE001 - any controller's fault
            raise self._fail(f"step at t = {state.t:.1f} s (reading its output)", exc) from None
        if problem is not None:
            raise ControllerError(f"controller {self.label} step at t = {state.t:.1f} s "
                                  f"returned {problem}")
        return out

    def _problem(self, out) -> str | None:
        """What in `out` breaks the interface, or None."""
        commands = getattr(out, "commands", _MISSING)
        if commands is _MISSING:
            return f"{_one_line(repr(out), 60)}: no commands (an output record is expected)"
        for name, shape in _COMMANDS:
            v = getattr(commands, name, _MISSING)
            if v is _MISSING:
                return (f"commands = {_one_line(repr(commands), 60)} without .{name} "
                        "(expected state.Commands)")
            problem = _array_problem(v, shape)
            if problem is not None:
                return f"commands.{name} {problem}"
        if not hasattr(out, "memory"):
            return "an output without memory"
        for name, shape in self._shapes:
            v = getattr(out, name, _MISSING)
            kind = v.__class__
            # The common cases inline, the float64 dtype by identity: this runs every period.
            if kind is np.ndarray:
                if v.shape == shape and (v.dtype is _F64 or v.dtype.kind in _NUMERIC):
                    continue
            elif kind in _SCALARS and shape == ():
                continue
            if v is _MISSING:
                return f"no {name!r}, a signal it declares"
            if shape is not None:
                problem = _array_problem(v, shape)
                if problem is not None:
                    return f"signal {name} {problem}"
        return None
