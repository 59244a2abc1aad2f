"""The event queue: the earliest predicted event of all spheres, in O(log N) per update.

Two levels. ``key[i]`` is sphere i's earliest event time (its interaction or its cell crossing).
Spheres are grouped in blocks of ``BLOCK`` consecutive rows; each block keeps its earliest key
(``block_min``) and which row holds it (``block_arg``), and a tournament tree over the blocks
(``tree_key``, ``tree_block``; node 1 is the root, the leaves start at ``len(tree_key) // 2``)
finds the earliest block. Most updates change neither a block's minimum nor the tree, and the tree
stays small enough to live in cache for 10⁶ spheres.
"""

import math

import numpy as np

from granframe.core.kernel import kernel
from granframe.engine.tables import CROSSING_TIME, EVENT_TIME

INF = math.inf
BLOCK = 32  #: spheres per block


def allocate(n: int) -> dict:
    """Empty queue arrays for n spheres (named as the loop's arguments)."""
    nblocks = -(-n // BLOCK)
    leaves = 1 << max(0, (nblocks - 1).bit_length())
    return {"key": np.full(n, INF), "block_min": np.full(nblocks, INF), "block_arg": np.zeros(nblocks, dtype=np.int64),
            "tree_key": np.full(2 * leaves, INF), "tree_block": np.zeros(2 * leaves, dtype=np.int64)}


@kernel(inline="always")
def earliest(block_arg, tree_key, tree_block):
    """(sphere, time) of the earliest event in the queue."""
    return block_arg[tree_block[1]], tree_key[1]


@kernel(inline="always")
def runner_up(block_arg, tree_key, tree_block):
    """The sphere with the earliest key outside the earliest block, or −1 if all those keys are inf.

    Nearly always the sphere of the event after the earliest one, which the loop prefetches while it
    handles the earliest (:mod:`granframe.core.prefetch`). The guess misses when the earliest block
    also holds the second-earliest key (about BLOCK / N of the time) or when the event's own new
    predictions come first; it decides only what is prefetched. Reads the siblings of the earliest
    block's leaf on its path up the tree.
    """
    node = tree_key.shape[0] // 2 + tree_block[1]
    best = INF
    blk = 0
    while node > 1:
        sib = node ^ 1
        if tree_key[sib] < best:
            best = tree_key[sib]
            blk = tree_block[sib]
        node >>= 1
    return block_arg[blk] if best < INF else -1


@kernel(inline="always")
def _pull_up(tree_key, tree_block, node):
    """Set a tree node to the earlier of its two children."""
    left = 2 * node
    right = left + 1
    if tree_key[left] <= tree_key[right]:
        tree_key[node] = tree_key[left]
        tree_block[node] = tree_block[left]
    else:
        tree_key[node] = tree_key[right]
        tree_block[node] = tree_block[right]


@kernel(inline="always")
def _tree_fix(tree_key, tree_block, block_min, b):
    """Carry block b's new minimum up the tree."""
    node = tree_key.shape[0] // 2 + b
    tree_key[node] = block_min[b]
    node >>= 1
    while node >= 1:
        _pull_up(tree_key, tree_block, node)
        node >>= 1


@kernel
def _block_scan(key, block_min, block_arg, b):
    """Recompute block b's minimum and its row."""
    lo = b * BLOCK
    hi = min(lo + BLOCK, key.shape[0])
    best = INF
    arg = lo
    for m in range(lo, hi):
        if key[m] < best:
            best = key[m]
            arg = m
    block_min[b] = best
    block_arg[b] = arg


@kernel(inline="always")
def update(key, block_min, block_arg, tree_key, tree_block, pred_t, i):
    """Sphere i has new predictions: update its key, its block and (if needed) the tree."""
    k = pred_t[i, EVENT_TIME]
    c = pred_t[i, CROSSING_TIME]
    if c < k:
        k = c
    old = key[i]
    key[i] = k
    b = i // BLOCK
    if k < block_min[b]:
        block_min[b] = k
        block_arg[b] = i
    elif block_arg[b] == i and k > old:
        _block_scan(key, block_min, block_arg, b)
    else:
        return
    _tree_fix(tree_key, tree_block, block_min, b)


@kernel
def build(key, block_min, block_arg, tree_key, tree_block, pred_t):
    """Build the queue from the predictions of every sphere."""
    for i in range(key.shape[0]):
        k = pred_t[i, EVENT_TIME]
        c = pred_t[i, CROSSING_TIME]
        key[i] = k if k <= c else c
    leaves = tree_key.shape[0] // 2
    for b in range(leaves):
        tree_block[leaves + b] = b
        if b < block_min.shape[0]:
            _block_scan(key, block_min, block_arg, b)
            tree_key[leaves + b] = block_min[b]
        else:
            tree_key[leaves + b] = INF
    for node in range(leaves - 1, 0, -1):
        _pull_up(tree_key, tree_block, node)
