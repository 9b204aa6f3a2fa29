"""Controller kinds: a scenario's ``[controller] kind`` resolved to a controller instance.

A kind is a built-in name of :data:`BUILTIN` or an import path
``package.module:Class`` of a class that satisfies ``controllers.interface``.
"""

from __future__ import annotations

import importlib

from marv_mujoco.controllers.interface import ControllerLoadError, check

BUILTIN = {
    "paper": "marv_mujoco.controllers.paper:PaperController",
    "lq": "marv_mujoco.controllers.lq:LqController",
}


def is_builtin(controller) -> bool:
    """Whether a controller is an instance of a built-in kind (not a subclass).

    The runner trusts only these to report the true reference element's
    ``path_s`` and ``path_error`` (they compute exactly that from an exact
    measurement); any other controller's are its own claims.
    """
    cls = type(controller)
    return f"{cls.__module__}:{cls.__qualname__}" in BUILTIN.values()


def _import(kind: str):
    module_name, _, attr = kind.partition(":")
    if not module_name or not attr:
        raise ControllerLoadError(
            f"controller kind {kind!r}: expected one of {', '.join(sorted(BUILTIN))} or an "
            "import path package.module:Class")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - a user's module: any error, in one line
        raise ControllerLoadError(f"controller kind {kind!r}: cannot import module "
                                  f"{module_name!r} ({type(exc).__name__}: {exc})") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ControllerLoadError(f"controller kind {kind!r}: module {module_name!r} "
                                      f"has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj


def load(kind: str):
    """A controller instance for a scenario's ``[controller] kind``.

    Args:
        kind: a name of :data:`BUILTIN`, or ``package.module:Class`` (the class is
            instantiated without arguments; it reads its parameters from the config).

    Returns:
        The controller.

    Raises:
        ControllerLoadError: an unknown name, a module that does not import, a
            missing class, or a class that does not satisfy the protocol.
    """
    factory = _import(BUILTIN.get(kind, kind))
    try:
        controller = factory() if isinstance(factory, type) else factory
    except Exception as exc:  # noqa: BLE001 - a user's constructor: report it in one line
        raise ControllerLoadError(f"controller kind {kind!r}: constructing it failed: "
                                  f"{type(exc).__name__}: {exc}") from None
    try:
        check(controller)
    except ControllerLoadError:
        raise
    except Exception as exc:  # noqa: BLE001 - e.g. a `signals` property that raises
        raise ControllerLoadError(f"controller kind {kind!r}: reading its members failed: "
                                  f"{type(exc).__name__}: {exc}") from None
    return controller
