"""The one in-memory cache of the package: bounded, thread-safe LRU maps of derived data.

Modelled on xarray's ``CachingFileManager``: a :class:`Cache` is keyed by *everything that
changes the value* (the caller's key: a frozen scene, a mesh digest, (lambda band, l_H/R,
nu, spec)) plus the package version; it holds at most ``maxsize`` entries, evicting the
least recently used; a lock guards the map, so threads may share it; every array a cache
hands out is read-only (:func:`freeze`), so no caller can change what another reads.

What is cached (one :class:`Cache` each): the band meshes (:mod:`leidensweep.mesh`), the
deflection operators per mesh (:mod:`leidensweep.kernels`), the finite sphere's finite-size corrections
(:mod:`leidensweep.coupling.condensed`) and the lambda tables of `infer` (:mod:`leidensweep.infer`).
Nothing here touches the disk.  Pool workers fill their own caches; a sweep keeps a worker's
caches warm by giving it contiguous runs of lambda (:mod:`leidensweep.sweep`).
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict

import numpy as np

from . import __version__

_ALL: list["Cache"] = []


def freeze(value):
    """Make the numpy arrays in `value` read-only (arrays, tuples, lists, dicts and frozen
    dataclasses of them, one level deep per container); returns `value`."""
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif isinstance(value, (tuple, list)):
        for v in value:
            freeze(v)
    elif isinstance(value, dict):
        for v in value.values():
            freeze(v)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
    return value


class Cache:
    """A bounded LRU map: :meth:`get` returns the cached value of a key or builds it."""

    def __init__(self, name: str, maxsize: int):
        if maxsize < 1:
            raise ValueError("maxsize must be >= 1")
        self.name, self.maxsize = name, maxsize
        self._data: OrderedDict = OrderedDict()
        self._lock = threading.RLock()
        self.hits = 0
        self.misses = 0
        _ALL.append(self)

    def _full(self, key) -> tuple:
        return (__version__, key)

    def get(self, key, build):
        """The value for `key`, else ``build()`` (frozen, then cached).  The build runs
        outside the lock (it may be long); when two threads build the same key, the first
        value stored wins and both return it."""
        k = self._full(key)
        with self._lock:
            if k in self._data:
                self._data.move_to_end(k)
                self.hits += 1
                return self._data[k]
            self.misses += 1
        value = freeze(build())
        with self._lock:
            if k in self._data:  # another thread stored it meanwhile
                return self._data[k]
            self._data[k] = value
            while len(self._data) > self.maxsize:
                self._data.popitem(last=False)
        return value

    def __contains__(self, key) -> bool:
        with self._lock:
            return self._full(key) in self._data

    def __len__(self) -> int:
        with self._lock:
            return len(self._data)

    def clear(self) -> None:
        with self._lock:
            self._data.clear()
            self.hits = self.misses = 0

    def __repr__(self) -> str:
        return f"<Cache {self.name}: {len(self)}/{self.maxsize}, {self.hits} hits, {self.misses} misses>"


def clear_all() -> None:
    """Empty every cache of the process (the cold baseline of the sweep benchmark)."""
    for c in _ALL:
        c.clear()


__all__ = ["Cache", "freeze", "clear_all"]
