"""Optional dependencies: import one, or say in one line which extra installs it.

The core install (the model, the controllers, the simulation, the paper's scenarios and figures)
needs none of these. Each lives in an extra of the package:

* ``mujoco``: the MuJoCo validation backend (``run --backend mujoco``, ``compare``,
  ``export-mjcf``);
* ``sweep``: sweeps and Monte Carlo studies (pyarrow and pandas for the run store, Dask for a
  cluster);
* ``tune``: tuning studies (Optuna, CMA-ES, pandas for the trials table).

This module is a leaf: it imports nothing of ours.
"""

from __future__ import annotations

import importlib
from types import ModuleType

PACKAGE = "bionic-reflex"


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the extra that installs it."""

    def __init__(self, extra: str, module: str) -> None:
        self.extra = extra
        super().__init__(
            f"{module} is not installed; install it with: pip install '{PACKAGE}[{extra}]'",
            name=module,
        )


def require(extra: str, module: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``extra``.

    Parameters
    ----------
    extra : str
        The extra of ``bionic-reflex`` that installs the module (``mujoco``, ``sweep``, ``tune``).
    module : str
        The module to import, e.g. ``"optuna"`` or ``"pyarrow.parquet"``.

    Returns
    -------
    module
        The imported module.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:  # the module, or one it needs, is missing or cannot load
        missing = (exc.name or module).partition(".")[0]
        raise MissingExtraError(extra, missing) from None


__all__ = ["PACKAGE", "MissingExtraError", "require"]
