"""Where a cold compile's time goes: seconds per compiled function, and how much LLVM's optimiser takes.

Compiles the paper's composition as the start-up line of ``benchmarks/engine.py`` does (50 spheres
on a lattice, the paper's collision rule and substrate, inelastic walls; no start protocol) in a
fresh process with empty caches and without a compile helper (``granframe.engine.ahead``: all of
the work in the one process), ``--repeats`` times, and records numba's compile events: each
function's own compile time (its callees' compiles subtracted), how many functions were compiled,
and numba's lowering to LLVM and machine code summed over them. Interleaved with those, fresh
processes compile the same with ``NUMBA_OPT=0`` (LLVM's optimisation passes at level 0): the
difference bounds what the optimiser costs. Prints a table; ``--markdown PAGE`` replaces its
section of that page::

    python benchmarks/compile_profile.py
    python benchmarks/compile_profile.py --markdown benchmarks/performance-notes.md
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
BEGIN, END = "<!-- compile: begin -->", "<!-- compile: end -->"


#: the steps of a compile that ``--child`` times (numba's and llvmlite's own functions, wrapped in that process)
PHASES = (
    ("numba.core.typed_passes", "BaseTypeInference", "run_pass", "numba's type inference"),
    ("numba.core.typed_passes", "NativeLowering", "run_pass", "numba's lowering to LLVM IR"),
    ("numba.core.codegen", "CPUCodeLibrary", "add_ir_module", "LLVM IR parsing"),
    ("numba.core.codegen", "CPUCodeLibrary", "_optimize_functions", "LLVM function passes"),
    ("numba.core.codegen", "CPUCodeLibrary", "_optimize_final_module", "LLVM module passes"),
    ("numba.core.codegen", "JITCodeLibrary", "_finalize_specific", "machine code"),
    ("numba.core.dispatcher", "_FunctionCompiler", "compile", "numba's other steps"),
)


def time_phases() -> dict:
    """Wrap the steps of :data:`PHASES` so that each adds its own time (nested steps subtracted) to the dict returned.

    A function's compile nests its callees' compiles (numba compiles a callee while typing its caller)
    and its LLVM steps (inside lowering), so every step counts only the time outside the steps it contains.
    """
    import importlib

    spent, stack = collections.Counter(), []

    def timed(orig, label):
        def step(*a, **k):
            stack.append([time.perf_counter(), 0.0])
            try:
                return orig(*a, **k)
            finally:
                t0, inner = stack.pop()
                dt = time.perf_counter() - t0
                spent[label] += dt - inner
                if stack:
                    stack[-1][1] += dt
        return step

    for module, cls, method, label in PHASES:
        owner = getattr(importlib.import_module(module), cls)
        setattr(owner, method, timed(getattr(owner, method), label))
    return spent


def child(out: str) -> None:
    """Compile the paper's composition here, recording every compile's own time; write them to ``out``."""
    from numba.core import event

    stack, own, count = [], collections.Counter(), collections.Counter()

    class Recorder(event.Listener):
        def on_start(self, ev):
            stack.append([ev.data["dispatcher"].py_func.__qualname__, time.perf_counter(), 0.0])

        def on_end(self, ev):
            name, t0, inner = stack.pop()
            spent = time.perf_counter() - t0
            own[name] += spent - inner
            count[name] += 1
            if stack:
                stack[-1][2] += spent

    event.register("numba:compile", Recorder())
    phases = time_phases()
    t0 = time.perf_counter()
    import granframe as gf

    sim = gf.Simulation(gf.lattice_state(50, seed=1), gf.VelocityDependentRestitution(), gf.RollingKineticFriction(),
                        gf.Walls((0.25, 0.25), alpha=0.9, beta=-0.85))
    sim.run(max_events=100)
    total = time.perf_counter() - t0
    import gc

    from numba.core.registry import CPUDispatcher

    lowering = 0.0
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher):
            for cres in obj.overloads.values():
                for passes in (cres.metadata or {}).get("pipeline_times", {}).values():
                    lowering += sum(p.init + p.run + p.finalize for name, p in passes.items()
                                    if "native_lowering" in name)
    with open(out, "w") as fh:
        json.dump({"total": total, "own": own, "count": count, "lowering": lowering, "phases": phases}, fh)


def run_child(tmp: str, tag: str, extra_env: dict) -> dict:
    out = os.path.join(tmp, f"{tag}.json")
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, f"nb-{tag}"),
               GRANFRAME_CACHE_DIR=os.path.join(tmp, f"gf-{tag}"), MPLBACKEND="Agg", GRANFRAME_COMPILE_HELPER="0",
               **extra_env)
    done = subprocess.run([sys.executable, __file__, "--child", out], env=env, capture_output=True, text=True)
    if done.returncode:
        sys.exit(f"compile_profile: the compiling process failed:\n{done.stderr}")
    return json.load(open(out))


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2])
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--top", type=int, default=12, help="functions listed")
    ap.add_argument("--repeats", type=int, default=3, help="processes of each kind (interleaved; medians)")
    ap.add_argument("--markdown", help="replace the compile section of this page (between its markers)")
    args = ap.parse_args()
    import engine

    fulls, nones = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            fulls.append(run_child(tmp, "opt3", {}))
            nones.append(run_child(tmp, "opt0", {"NUMBA_OPT": "0"}))
    med = statistics.median
    full = {"total": med(r["total"] for r in fulls), "lowering": med(r["lowering"] for r in fulls),
            "count": fulls[0]["count"]}
    none = {"total": med(r["total"] for r in nones)}
    own = collections.Counter({name: med(r["own"].get(name, 0.0) for r in fulls) for name in fulls[0]["own"]})
    compiles = sum(full["count"].values())
    saved = full["total"] - none["total"]
    phases = {label: med(r["phases"].get(label, 0.0) for r in fulls) for *_, label in PHASES}
    lines = [BEGIN,
             f"Generated by `python benchmarks/compile_profile.py --markdown benchmarks/performance-notes.md` at "
             f"{engine.commit()} ({engine.machine()}).",
             "",
             f"The paper's composition compiled in a fresh process with empty caches, no compile helper "
             f"(medians of {args.repeats} "
             f"processes): {full['total']:.1f} s from `import` to the first events, {compiles} functions compiled "
             f"(their own times add up to {sum(own.values()):.1f} s), of which numba's lowering to LLVM and machine "
             f"code {full['lowering']:.1f} s. With `NUMBA_OPT=0` (interleaved with those) the same takes "
             f"{none['total']:.1f} s ({abs(saved):.1f} s {'less' if saved >= 0 else 'more'}). The "
             "own time of each step, summed over the functions (medians): "
             + ", ".join(f"{label} {phases[label]:.1f} s" for label in sorted(phases, key=phases.get, reverse=True))
             + ". The functions that take longest (own time, callees' compiles subtracted):",
             "",
             "| function | compiles | own compile s |", "| --- | ---: | ---: |"]
    lines += [f"| `{name}` | {full['count'][name]} | {sec:.2f} |" for name, sec in own.most_common(args.top)]
    rest = own.most_common()[args.top:]
    if rest:
        lines.append(f"| the other {len(rest)} functions | {sum(full['count'][name] for name, _ in rest)} | "
                     f"{sum(s for _, s in rest):.2f} (median {sorted(s for _, s in rest)[len(rest) // 2]:.2f}) |")
    lines.append(END)
    engine.publish_section("\n".join(lines), args.markdown, BEGIN, END)


if __name__ == "__main__":
    main()
