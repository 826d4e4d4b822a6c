"""numba's on-disk cache of a module keyed also on the source of the modules it compiles in.

numba stamps a cached function with the hash of the file that defines it, and
only that file: the n-joint kernel (:mod:`impedance_pbd.simulation._nlink_kernel`)
links the chain's kernels (:mod:`impedance_pbd.robots._chain`) into its own
machine code, so after an edit of the chain alone a stale cache would run the old
chain.  :func:`key_cache_on` registers cache locators (numba's extension point,
the classes it tries in turn to place a function's cache) that serve the given
module's functions only and stamp them with the hash of that module *and* of its
dependencies: an edit of either recompiles.  Every other function keeps numba's
own locators.  With a numba whose caching internals differ, or with
``NUMBA_CACHE_LOCATOR_CLASSES`` set, nothing is registered and the cache behaves
as numba's (the module docstring says what to delete then).
"""

from __future__ import annotations

import functools
import hashlib
import os


@functools.cache
def _file_hash(path: str, mtime: float, size: int) -> str:
    """SHA-256 of a file's bytes (memoised on its time stamp and size, as numba's)."""
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def sources_stamp(paths: tuple[str, ...]) -> tuple[str, ...]:
    """The hashes of the files ``paths`` (each re-read when its time stamp or size changes).

    Parameters
    ----------
    paths : tuple of str
        Source files.

    Returns
    -------
    tuple of str
        One SHA-256 hex digest per file.
    """
    out = []
    for p in paths:
        st = os.stat(p)
        out.append(_file_hash(p, st.st_mtime, st.st_size))
    return tuple(out)


def _norm(path: str) -> str:
    return os.path.normcase(os.path.realpath(path))


def key_cache_on(owner: str, dependencies: tuple[str, ...]) -> bool:
    """Stamp the numba cache of the functions defined in ``owner`` with ``dependencies`` too.

    Call before the module's ``@njit(cache=True)`` decorators run (numba picks a
    function's cache locator when it is decorated).

    Parameters
    ----------
    owner : str
        The source file whose functions' caches are keyed (``__file__``).
    dependencies : tuple of str
        Source files compiled into them.

    Returns
    -------
    bool
        True if the locators were registered (False: numba's internals differ, or
        ``NUMBA_CACHE_LOCATOR_CLASSES`` overrides the locators; numba's own cache).
    """
    try:
        from numba.core import caching, config

        bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                 caching.UserWideCacheLocator)
        impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")  # noqa: B009  # numba < 0.61
        registry = impl._locator_classes
    except (ImportError, AttributeError):  # pragma: no cover - another numba
        return False
    if getattr(config, "CACHE_LOCATOR_CLASSES", None):
        return False
    own, deps = _norm(owner), tuple(_norm(d) for d in dependencies)
    if any(getattr(c, "_keyed_owner", None) == own for c in registry):
        return True  # a reload of the module: registered already

    def make(base):
        def from_function(cls, py_func, py_file):
            if _norm(py_file) != own:
                return None
            return super(cls, cls).from_function(py_func, py_file)

        def get_source_stamp(self):
            return (base.get_source_stamp(self), sources_stamp(deps))

        return type(f"Keyed{base.__name__}", (base,),
                    {"_keyed_owner": own, "from_function": classmethod(from_function),
                     "get_source_stamp": get_source_stamp})

    registry[:0] = [make(b) for b in bases]
    return True
