"""Optional dependencies: which extra of ``pyproject.toml`` brings which module, and the one error.

The core install (``pip install trctl``) is what the controller needs on a rover computer plus what
makes the ``trctl`` command start: numpy, numba, click and the TOML writer. Everything else comes with
an extra, imported only where it is used:

=========  ==========================================  ==============================================
extra      modules                                     used by
=========  ==========================================  ==============================================
``io``     pyarrow, mcap                               Parquet and MCAP logs (``trctl.io.logs``)
``sim``    mujoco, tqdm, scipy                         the physics testbed, progress bars, profiles
``plot``   matplotlib                                  every figure
``stats``  scipy                                       statistics of the assessment tools
``ros``    rosbags, mcap-ros2-support                  ROS 2 bags in and out (``trctl.io.ros``)
``urdf``   yourdfpy                                    URDF in and out (``trctl.io.urdf``)
``all``    all of the above
=========  ==========================================  ==============================================

``require(module)`` imports a module or raises ``MissingExtra`` whose message is one line naming the
extra to install; ``missing_extra(exc)`` turns a ``ModuleNotFoundError`` raised deeper down into that
line (the CLI does this for every verb).
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["EXTRAS", "MissingExtra", "require", "missing_extra"]

#: Top-level module name -> the extra that installs it.
EXTRAS: dict[str, str] = {
    "pyarrow": "io",
    "mcap": "io",
    "mcap_ros2": "ros",
    "rosbags": "ros",
    "yourdfpy": "urdf",
    "mujoco": "sim",
    "tqdm": "sim",
    "scipy": "stats",
    "matplotlib": "plot",
    "ray": "ray",
}


class MissingExtra(ImportError):
    """An optional dependency is not installed; the message names the extra that brings it."""


def _message(module: str) -> str:
    top = module.split(".")[0]
    extra = EXTRAS.get(top)
    if extra is None:
        return f"the optional module {top!r} is not installed"
    return f"this needs the optional module {top!r}: pip install 'trctl[{extra}]'"


def require(module: str) -> ModuleType:
    """Import ``module`` (dotted name) or raise ``MissingExtra`` naming the extra to install.

    Parameters: ``module`` — the module to import, e.g. ``"pyarrow.parquet"``.

    >>> require("math").sqrt(4.0)
    2.0
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name and e.name.split(".")[0] in EXTRAS:
            raise MissingExtra(_message(e.name)) from None
        raise


def missing_extra(exc: BaseException) -> str | None:
    """The one-line message for ``exc`` if it is a missing optional dependency, else ``None``.

    Parameters: ``exc`` — an exception caught around a call that may import optional modules.
    """
    if isinstance(exc, MissingExtra):
        return str(exc)
    if isinstance(exc, ModuleNotFoundError) and exc.name and exc.name.split(".")[0] in EXTRAS:
        return _message(exc.name)
    return None
