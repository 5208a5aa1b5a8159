"""The one cache: bounded LRU, keyed by everything that changes the value, read-only values,
safe under threads; and the keys its users give it."""

import threading

import numpy as np
import pytest

from leidensweep.cache import Cache
from leidensweep.scene import Scene


def test_lru_bound_and_read_only_values():
    c = Cache("t", 2)
    a = c.get("a", lambda: np.zeros(3))
    assert not a.flags.writeable and c.get("a", lambda: 1 / 0) is a
    c.get("b", lambda: np.ones(1))
    c.get("c", lambda: np.ones(1))  # evicts "a", the least recently used
    assert "a" not in c and len(c) == 2 and (c.hits, c.misses) == (1, 3)
    with pytest.raises(ValueError):
        a[0] = 1.0


def test_threads_share_one_value_per_key():
    c = Cache("threads", 4)
    built = []

    def build():
        built.append(1)
        return np.arange(5.0)

    got = []
    ts = [threading.Thread(target=lambda: got.append(c.get(("k", 1), build))) for _ in range(16)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert len(got) == 16 and all(g is got[0] for g in got) and len(c) == 1


def test_infer_tables_are_keyed_by_the_whole_scene():
    """The defect this cache fixed: a refined, tighter scene got the default scene's table."""
    from leidensweep.infer import table_for

    a = table_for(Scene(), False)
    b = table_for(Scene(refine=2.0, tol=1e-6), False)
    assert a is not b and table_for(Scene(), False) is a
