"""`cosim.cache_saves`: numba's cache saves, one at a time between processes, the data before the index."""

import os
import threading
import time

from numba.core.caching import IndexDataCacheFile

from cosim.cache_saves import lock_cache_saves


def _cache_file(where) -> IndexDataCacheFile:
    """One function's cache in `where`, as numba makes it (the name and the source stamp are made up)."""
    return IndexDataCacheFile(str(where), "module.function-1.py311", ("source stamp", 1))


def test_a_save_that_comes_during_another_waits_and_both_are_kept(tmp_path):
    # numba's own save: B, saving between A's read of the index and A's writes, picks the same data file, and
    # one of the two entries is lost (or names the other's machine code)
    assert lock_cache_saves()
    a, b = _cache_file(tmp_path), _cache_file(tmp_path)
    read_index = a._load_index
    others = []

    def slow_read():
        overloads = read_index()
        other = threading.Thread(target=b.save, args=(("signature b",), "machine code b"))
        other.start()
        others.append(other)
        time.sleep(0.2)  # B saves now, unless something holds it back
        return overloads

    a._load_index = slow_read
    a.save(("signature a",), "machine code a")
    others[0].join()
    fresh = _cache_file(tmp_path)
    assert fresh.load(("signature a",)) == "machine code a"
    assert fresh.load(("signature b",)) == "machine code b"


def test_the_index_names_only_data_already_written(tmp_path):
    assert lock_cache_saves()
    cache = _cache_file(tmp_path)
    write_index = cache._save_index
    seen = []

    def checked_write(overloads):
        seen.extend(os.path.exists(os.path.join(tmp_path, name)) for name in overloads.values())
        write_index(overloads)

    cache._save_index = checked_write
    cache.save(("signature a",), "machine code a")
    cache.save(("signature b",), "machine code b")
    cache.save(("signature a",), "machine code a, again")
    assert seen == [True, True, True, True, True]
    assert _cache_file(tmp_path).load(("signature a",)) == "machine code a, again"
