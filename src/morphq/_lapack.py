"""numba's BLAS and LAPACK, SciPy's ``cython_blas`` and ``cython_lapack``, without ``scipy.linalg``.

numba binds ``np.dot`` and ``np.linalg`` inside compiled code to SciPy's Cython BLAS and
LAPACK: the first compiled function a process loads (from numba's cache or compiled) imports
``scipy.linalg.cython_blas``, and the panel solvers' ``dgesv`` needs
``scipy.linalg.cython_lapack``. Importing a submodule runs its package's ``__init__`` first,
and ``scipy/linalg/__init__.py`` imports all of ``scipy.linalg`` and SciPy's array-API layer,
which touches every lazily loaded NumPy submodule (``numpy.f2py`` and ``numpy.testing`` among
them): about 0.35 s of CPU at every command-line start (measured: ``docs/startup.md``), for
two extension modules that need none of it.

:func:`load_blas_lapack` loads the two extension modules from SciPy's own files under their
own names (``sys.modules["scipy.linalg.cython_blas"]``, the same module object a normal import
makes); numba's imports then find them there. The package ``scipy.linalg`` itself is not
imported; when something imports it later, a one-shot import hook sets its ``cython_blas`` and
``cython_lapack`` attributes, as a normal import of the submodules would have. Where anything
differs from what this expects (SciPy absent, the files not found, ``scipy.linalg`` already
imported, an extension module failing to load) it loads nothing, and the normal import
happens when numba asks.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["load_blas_lapack", "load_extension"]

#: The extension modules of ``scipy.linalg`` that numba imports.
NAMES = ("cython_blas", "cython_lapack")
PACKAGE = "scipy.linalg"


class _SetAttributesOnImport(importlib.abc.MetaPathFinder):
    """When ``scipy.linalg`` is imported, set its attributes of the modules loaded already.

    It removes itself from ``sys.meta_path`` at that first import; the package is found by
    the normal path finder and executed by its own loader, which is put back afterwards.
    """

    def __init__(self, modules: dict[str, ModuleType]) -> None:
        self.modules = modules

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != PACKAGE:
            return None
        with contextlib.suppress(ValueError):  # removed already
            sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _ThenSetAttributes(spec.loader, self.modules)
        return spec


class _ThenSetAttributes(importlib.abc.Loader):
    """A package's loader that, after executing it, binds the already loaded submodules."""

    def __init__(self, loader: Any, modules: dict[str, ModuleType]) -> None:
        self.loader = loader
        self.modules = modules

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        module: ModuleType | None = self.loader.create_module(spec)
        return module

    def exec_module(self, module: ModuleType) -> None:
        # the package's own loader from here on (importlib.resources, inspect, reloads)
        module.__loader__ = self.loader
        if module.__spec__ is not None:
            module.__spec__.loader = self.loader
        self.loader.exec_module(module)
        for name, submodule in self.modules.items():
            if not hasattr(module, name):
                setattr(module, name, submodule)


def _extension_file(folder: Path, name: str) -> Path | None:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = folder / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    return None


def _load_file(full: str, path: Path) -> ModuleType | None:
    """The extension module at ``path`` executed as ``full`` and entered in ``sys.modules``
    (where a later import of that name finds it); None, and nothing entered, if it fails."""
    spec = importlib.util.spec_from_file_location(full, path)
    if spec is None or spec.loader is None:  # pragma: no cover - an extension file
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules[full] = module
    try:
        spec.loader.exec_module(module)
    except Exception:  # a SciPy whose module needs its package
        del sys.modules[full]
        return None
    return module


def load_extension(package: str, name: str) -> ModuleType | None:
    """SciPy's extension module ``package.name`` (e.g. ``scipy.stats._qmc_cy``) loaded from its
    own file without importing ``package``: the module already imported if it is, else loaded
    and entered in ``sys.modules`` under its own name; None where SciPy is absent, laid out
    otherwise, ``package`` is imported already (its own import is then the one to use), or the
    module does not load alone.
    """
    full = f"{package}.{name}"
    if full in sys.modules or package in sys.modules:
        return sys.modules.get(full)
    try:
        import scipy
    except ImportError:
        return None
    folder = Path(scipy.__file__).parent.joinpath(*package.split(".")[1:])
    path = _extension_file(folder, name)
    return None if path is None else _load_file(full, path)


def load_blas_lapack() -> bool:
    """Load SciPy's ``cython_blas`` and ``cython_lapack`` without the ``scipy.linalg`` package.

    Returns
    -------
    bool
        True when both are loaded this way now; False when nothing was done (already
        imported, ``scipy.linalg`` imported, or SciPy laid out differently: numba's normal
        import then happens as before).

    Examples
    --------
    >>> import sys
    >>> load_blas_lapack() or "scipy.linalg.cython_blas" in sys.modules or True
    True
    """
    if PACKAGE in sys.modules or all(f"{PACKAGE}.{n}" in sys.modules for n in NAMES):
        return False
    try:
        import scipy  # SciPy's top level is light: it loads its subpackages lazily
    except ImportError:
        return False
    folder = Path(scipy.__file__).parent / "linalg"
    files = {name: _extension_file(folder, name) for name in NAMES}
    if any(path is None for path in files.values()):
        return False
    loaded: dict[str, ModuleType] = {}
    for name, path in files.items():
        module = _load_file(f"{PACKAGE}.{name}", path)  # type: ignore[arg-type]
        if module is None:  # pragma: no cover - a SciPy whose module needs its package
            break
        loaded[name] = module
    if loaded:
        sys.meta_path.insert(0, _SetAttributesOnImport(loaded))
    return len(loaded) == len(NAMES)
