"""The event queue against a plain-Python queue that re-plays every tree node on each update.

After any sequence of key changes (ties, infinities and repeated values included) the compiled
queue must hold exactly the same arrays as the reference below — the same earliest sphere, with
the same choice among equal times — and the earliest time must be the minimum of all keys.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from granframe.engine import queue
from granframe.engine.tables import CROSSING_TIME, EVENT_TIME

INF = math.inf


def reference_update(q, pred_t, i):
    """The queue update written out: new key, block minimum (first row wins ties), every tree node
    from the block's leaf to the root recomputed from its two children (the left wins ties)."""
    key, block_min, block_arg, tree_key, tree_block = (q[k] for k in ("key", "block_min", "block_arg", "tree_key",
                                                                          "tree_block"))
    old = key[i]
    key[i] = min(pred_t[i, EVENT_TIME], pred_t[i, CROSSING_TIME])
    b = i // queue.BLOCK
    if key[i] < block_min[b]:
        block_min[b], block_arg[b] = key[i], i
    elif block_arg[b] == i and key[i] > old:
        rows = range(b * queue.BLOCK, min((b + 1) * queue.BLOCK, len(key)))
        block_min[b], block_arg[b] = INF, rows[0]
        for m in rows:
            if key[m] < block_min[b]:
                block_min[b], block_arg[b] = key[m], m
    else:
        return
    node = len(tree_key) // 2 + b
    tree_key[node] = block_min[b]
    node //= 2
    while node >= 1:
        left, right = 2 * node, 2 * node + 1
        pick = left if tree_key[left] <= tree_key[right] else right
        tree_key[node], tree_block[node] = tree_key[pick], tree_block[pick]
        node //= 2


times = st.one_of(st.sampled_from([0.0, 0.5, 1.0, 2.0, INF]), st.floats(0.0, 10.0))


@settings(max_examples=150, deadline=None)
@given(n=st.integers(1, 200), data=st.data())
def test_queue_matches_the_reference_after_every_update(n, data):
    pred_t = np.full((n, 3), INF)
    pred_t[:, EVENT_TIME] = data.draw(st.lists(times, min_size=n, max_size=n))
    pred_t[:, CROSSING_TIME] = data.draw(st.lists(times, min_size=n, max_size=n))
    q = queue.allocate(n)
    queue.build(q["key"], q["block_min"], q["block_arg"], q["tree_key"], q["tree_block"], pred_t)
    ref = {k: v.copy() for k, v in q.items()}
    for _ in range(data.draw(st.integers(1, 60))):
        # mostly the earliest sphere (as the loop does), sometimes any other
        i = int(q["block_arg"][q["tree_block"][1]]) if data.draw(st.booleans()) else data.draw(st.integers(0, n - 1))
        pred_t[i, EVENT_TIME] = data.draw(times)
        pred_t[i, CROSSING_TIME] = data.draw(times)
        queue.update(q["key"], q["block_min"], q["block_arg"], q["tree_key"], q["tree_block"], pred_t, i)
        reference_update(ref, pred_t, i)
        for name in q:
            np.testing.assert_array_equal(q[name], ref[name], err_msg=name)
        j, t = queue.earliest(q["block_arg"], q["tree_key"], q["tree_block"])
        assert t == q["key"].min() and q["key"][j] == t


@settings(max_examples=150, deadline=None)
@given(n=st.integers(1, 300), data=st.data())
def test_runner_up_is_the_earliest_sphere_outside_the_earliest_block(n, data):
    """queue.runner_up (what the loop prefetches) against the keys themselves: among the spheres of
    every block but the earliest one, one whose key is the smallest (−1 if all those keys are inf)."""
    pred_t = np.full((n, 3), INF)
    pred_t[:, EVENT_TIME] = data.draw(st.lists(times, min_size=n, max_size=n))
    q = queue.allocate(n)
    queue.build(q["key"], q["block_min"], q["block_arg"], q["tree_key"], q["tree_block"], pred_t)
    for _ in range(data.draw(st.integers(0, 20))):  # the queue after updates, not only as built
        i = data.draw(st.integers(0, n - 1))
        pred_t[i, EVENT_TIME] = data.draw(times)
        queue.update(q["key"], q["block_min"], q["block_arg"], q["tree_key"], q["tree_block"], pred_t, i)
    first, _ = queue.earliest(q["block_arg"], q["tree_key"], q["tree_block"])
    others = np.array([m for m in range(n) if m // queue.BLOCK != first // queue.BLOCK], dtype=np.int64)
    r = queue.runner_up(q["block_arg"], q["tree_key"], q["tree_block"])
    if others.size == 0 or np.all(q["key"][others] == INF):
        assert r == -1
    else:
        assert r // queue.BLOCK != first // queue.BLOCK
        assert q["key"][r] == q["key"][others].min()
