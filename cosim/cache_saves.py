"""Numba's cache saves made safe between processes that compile at once.

Numba saves a compiled function (`numba.core.caching.IndexDataCacheFile.save`) by loading its index file,
picking a free data file name, writing the index, then the data, with no lock between processes. Here two
processes often compile at once: a pool's workers, and the background compile beside a command
(`cosim.precompile`). Two that save different signatures of one function at the same moment can both pick
data file 1; the index may then end up naming one signature and the data file holding the other's machine
code, which a later process loads for the wrong argument types. And a process that reads the index between
the index write and the data write finds an entry whose data is missing, or is a stale one under that name.

`lock_cache_saves()` replaces that `save` by one that holds an exclusive lock (`SAVE_LOCK`, one file per cache
directory) while it loads the index, picks the name, writes the data and only then the index: a reader sees
an entry only once its data is written, and no two saves interleave. Loads take no lock (numba writes each
file to a temporary name and renames it, so a read never sees half a file).
"""

from __future__ import annotations

import itertools
import os

try:
    import fcntl
except ImportError:  # not POSIX: numba's own save stays
    fcntl = None

SAVE_LOCK = "numba-saves.lock"


def lock_cache_saves() -> bool:
    """Install the locked save (module docstring) once per process; False where it cannot be (no `fcntl`, or a
    numba without the index file class this replaces)."""
    try:
        from numba.core.caching import IndexDataCacheFile
    except ImportError:
        return False
    if fcntl is None or not all(hasattr(IndexDataCacheFile, name) for name in
                                ("_load_index", "_save_index", "_save_data", "_data_name")):
        return False
    if getattr(IndexDataCacheFile.save, "locked", False):
        return True

    def save(self, key, data) -> None:
        """Save the entry `key` with its `data`: under the directory's lock, the data first, then the index."""
        with open(os.path.join(self._cache_path, SAVE_LOCK), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            overloads = self._load_index()
            name = overloads.get(key)
            if name is None:
                taken = set(overloads.values())
                name = next(n for n in map(self._data_name, itertools.count(1)) if n not in taken)
            self._save_data(name, data)
            overloads[key] = name
            self._save_index(overloads)

    save.locked = True
    IndexDataCacheFile.save = save
    return True
