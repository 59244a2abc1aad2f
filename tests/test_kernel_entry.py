"""Kernels are compiled without numba's Python wrapper; calls from Python go to a separate Python entry."""

import json
import math
import os
import subprocess
import sys

import numpy as np

from granframe.core.kernel import Kernel, kernel


@kernel(cache=False)
def _hypot_row(a, i):
    return math.sqrt(a[i, 0] * a[i, 0] + a[i, 1] * a[i, 1])


@kernel(cache=False)
def _sum_of_rows(a):
    total = 0.0
    for i in range(a.shape[0]):
        total += _hypot_row(a, i)
    return total


def _wrappers(ir: str) -> list[str]:
    """Names of the numba Python wrappers defined in an LLVM module."""
    return [line for line in ir.splitlines() if line.startswith("define") and "@_ZN7cpython" in line]


def test_compiled_callers_get_no_python_wrapper_and_python_calls_get_one():
    a = np.array([[3.0, 4.0], [5.0, 12.0], [8.0, 15.0]])
    assert isinstance(_hypot_row, Kernel)
    assert _sum_of_rows(a) == 5.0 + 13.0 + 17.0  # from Python: runs _sum_of_rows' Python entry
    # the callee was compiled for the compiled caller only, without a wrapper, and has no Python entry yet
    assert "_python_entry" not in _hypot_row.__dict__
    (callee_ir,) = _hypot_row.inspect_llvm().values()
    assert _wrappers(callee_ir) == []
    # a call from Python builds the entry, which has the wrapper and gives the same answer
    assert _hypot_row(a, 1) == 13.0
    (entry_ir,) = _hypot_row.python_entry.inspect_llvm().values()
    assert len(_wrappers(entry_ir)) == 1
    # a function only Python calls shows its entry's code and cache figures
    assert len(_sum_of_rows.overloads) == 0
    assert _sum_of_rows.inspect_llvm() == _sum_of_rows.python_entry.inspect_llvm()
    assert _sum_of_rows.stats == _sum_of_rows.python_entry.stats


def test_a_cached_kernel_and_its_python_entry_use_separate_cache_files():
    from granframe.physics.impulse import pair_impulse

    own = pair_impulse._cache._cache_file._index_name
    entry = pair_impulse.python_entry._cache._cache_file._index_name
    assert own != entry and entry.endswith(".nbi") and "-python" in entry
    # both are stamped with the digest of granframe's compiled sources
    assert pair_impulse._cache._cache_file._source_stamp == pair_impulse.python_entry._cache._cache_file._source_stamp


_CACHE_SCRIPT = """
import json, sys
sys.path.insert(0, sys.argv[1])
import granframe
from granframe.core.kernel import cached_for_these_sources, disk_cached
import user_kernel
before = cached_for_these_sources(user_kernel.twice)
value = user_kernel.twice(21.0)
print(json.dumps({"before": before, "after": cached_for_these_sources(user_kernel.twice), "value": value,
                  "on_disk": disk_cached(user_kernel.twice)}))
"""


def test_a_kernel_counts_as_cached_only_for_the_sources_it_was_compiled_from(tmp_path):
    source = tmp_path / "user_kernel.py"
    source.write_text("from granframe.core.kernel import kernel\n\n\n@kernel\ndef twice(x):\n    return 2.0 * x\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nb"))

    def run():
        out = subprocess.run([sys.executable, "-c", _CACHE_SCRIPT, str(tmp_path)], env=env, capture_output=True,
                             text=True, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])

    first, second = run(), run()
    assert first["on_disk"] and not first["before"] and first["after"] and first["value"] == 42.0
    assert second["before"] and second["value"] == 42.0
    source.write_text(source.read_text().replace("2.0 * x", "x + x"))  # the index on disk is now for other sources
    third = run()
    assert not third["before"] and third["after"] and third["value"] == 42.0
