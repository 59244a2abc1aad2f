"""Where the event loop's time goes: a sampling profile of the compiled loop, per function.

Runs a system of ``benchmarks/engine.py`` under ``perf record`` in a fresh process with empty numba
caches, so that the loop is compiled in that process and its machine code can be named: the
process writes perf's map of JIT symbols (``/tmp/perf-<pid>.map``) before it exits. perf samples
only the measured window (it starts disabled and the process switches it on and off through a
control FIFO), and only samples in the compiled loop's functions count; helpers that LLVM inlined
are inside their callers (``run`` holds the event dispatch and the queue's inlined parts). Systems:
``disks`` (default; area fraction 0.3, periodic, melted for 20 N events, then ``--events`` events)
and ``friction`` (the paper's physics from its thermalised start to rest; ``--events`` unused).
Needs Linux ``perf`` (5.9 or newer)::

    python benchmarks/loop_profile.py                        # N = 4096, 4·10⁶ events
    python benchmarks/loop_profile.py --n 65536 --events 8000000
    python benchmarks/loop_profile.py --system friction --n 10000
    python benchmarks/loop_profile.py --markdown benchmarks/performance-notes.md   # the section of that page
    python benchmarks/loop_profile.py --instructions 30      # the hottest machine instructions too

Prints the share of the loop's samples per function, and the events per pair collision with the
shares of cell crossings and stale predictions from the run's own event counts.
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
BEGIN, END = "<!-- profile: begin -->", "<!-- profile: end -->"


def child(system: str, n: int, events: int, counts_path: str, control: str) -> None:
    """Run the system (in the process perf records, sampled only in the measured window) and write
    the JIT symbol map and the window's event counts."""
    import engine

    if system == "friction":
        sim = engine.paper_friction(n)
        sim.run(max_events=1)  # compiles the loop outside the window
    else:
        sim = engine.elastic_disks(n)
        sim.run(max_events=20 * n)
    before = dict(sim.event_counts)
    with open(control, "w") as ctl:
        ctl.write("enable\n")
        ctl.flush()
        if system == "friction":
            sim.run(until_rest=True)
        else:
            sim.run(max_events=events)
        ctl.write("disable\n")
    counts = {k: sim.event_counts[k] - before[k] for k in before}
    entries = {}
    mod = sim.scheduler.mod
    import granframe.engine.cells as cells
    import granframe.engine.motion as motion
    import granframe.engine.queue as queue

    for space in (mod, cells, motion, queue):
        for name in dir(space):
            dispatcher = getattr(space, name)
            # a kernel called from Python (``run``) was compiled as its Python entry (granframe.core.kernel.Kernel)
            entry = getattr(dispatcher, "__dict__", {}).get("_python_entry")
            for cres in [*getattr(dispatcher, "overloads", {}).values(), *getattr(entry, "overloads", {}).values()]:
                library = cres.library
                for f in library._final_module.functions:
                    if not f.is_declaration:
                        address = library.get_pointer_to_function(f.name)
                        if address:
                            entries[address] = f.name
    addresses = sorted(entries)
    code = {}
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for k, a in enumerate(addresses):
            size = min(addresses[k + 1] - a, 1 << 20) if k + 1 < len(addresses) else 1 << 16
            fh.write(f"{a:x} {size:x} granframe:{short_name(entries[a])}\n")
            code[f"{a:x}"] = ctypes.string_at(a, min(size, 1 << 16)).hex()  # for --instructions
    with open(counts_path, "w") as fh:
        json.dump({"counts": counts, "code": code}, fh)


def short_name(symbol: str) -> str:
    """The function's dotted Python name from numba's mangled symbol (``_ZN9granframe6engine5queue...``)."""
    if not symbol.startswith("_ZN"):
        return symbol[:60]
    parts, k = [], 3
    while k < len(symbol) and symbol[k].isdigit():
        j = k
        while symbol[j].isdigit():
            j += 1
        size = int(symbol[k:j])
        parts.append(symbol[j:j + size])
        k = j + size
    name = parts[-1] if parts else symbol
    name = re.sub(r"B\d+v\d+.*$", "", name)  # numba's version and ABI tags
    module = parts[:-1]
    if module and module[0].startswith("granframe_loop_"):
        module = ["loop"]
    return ".".join(module[1:] if module and module[0] == "granframe" else module) + "." + name


def profile(system: str, n: int, events: int) -> tuple[list[tuple[str, float]], dict, tuple]:
    """(function, share of the loop's samples) sorted by share, the event counts of the window, and
    (samples per instruction address, machine code per function start) for :func:`instructions`."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "nb"), GRANFRAME_CACHE_DIR=os.path.join(tmp, "gf"))
        data = os.path.join(tmp, "perf.data")
        counts_path = os.path.join(tmp, "counts.json")
        control = os.path.join(tmp, "perf.ctl")
        os.mkfifo(control)
        subprocess.run(["perf", "record", "-q", "-e", "cpu-clock", "-F", "2000", "-D", "-1",
                        f"--control=fifo:{control}", "-o", data, sys.executable, os.path.abspath(__file__),
                        "--child", system, str(n), str(events), counts_path, control], env=env, check=True)
        report = subprocess.run(["perf", "report", "-i", data, "--stdio", "--no-children", "--sort", "symbol"],
                                capture_output=True, text=True, check=True).stdout
        samples = subprocess.run(["perf", "script", "-i", data, "-F", "ip,sym"], capture_output=True, text=True,
                                 check=True).stdout
        with open(counts_path) as fh:
            child_out = json.load(fh)
    shares = collections.Counter()
    for line in report.splitlines():
        m = re.match(r"\s*([\d.]+)%\s+\[\.\]\s+granframe:(\S+)", line)
        if m:
            shares[m.group(2)] += float(m.group(1))
    total = sum(shares.values()) or 1.0
    ips = collections.Counter(int(p[0], 16) for p in (line.split() for line in samples.splitlines())
                              if len(p) >= 2 and p[1].startswith("granframe:"))
    return [(name, 100 * s / total) for name, s in shares.most_common()], child_out["counts"], (ips, child_out["code"])


def instructions(ips, code, top):
    """The ``top`` instructions with most samples (share of the loop's samples, address, disassembly), and
    the share of samples on push instructions: the arguments calls copy onto the stack."""
    total = sum(ips.values()) or 1
    hot, pushes = [], 0.0
    for start_hex, hexcode in code.items():
        start = int(start_hex, 16)
        mine = {ip: c for ip, c in ips.items() if start <= ip < start + len(hexcode) // 2}
        if not mine:
            continue
        with tempfile.NamedTemporaryFile(suffix=".bin") as fh:
            fh.write(bytes.fromhex(hexcode))
            fh.flush()
            listing = subprocess.run(["objdump", "-D", "-b", "binary", "-mi386:x86-64", f"--adjust-vma={start:#x}",
                                      fh.name], capture_output=True, text=True, check=True).stdout
        for line in listing.splitlines():
            m = re.match(r"\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(.*)", line)
            if m and int(m.group(1), 16) in mine:
                share = 100 * mine[int(m.group(1), 16)] / total
                hot.append((share, m.group(1), m.group(2).strip()))
                if m.group(2).startswith("push"):
                    pushes += share
    hot.sort(reverse=True)
    return hot[:top], pushes


def markdown(system: str, n: int, events: int, rows, counts) -> str:
    import engine

    pairs = max(counts.get("pair", 0), 1)
    total = sum(counts.values())
    command = f"--n {n} --events {events}" if system == "disks" else f"--system {system} --n {n}"
    what = "Elastic disks" if system == "disks" else "Paper friction, thermalised start to rest"
    lines = [BEGIN, f"Generated by `python benchmarks/loop_profile.py {command}` "
             f"at {engine.commit()} ({engine.machine()}).", "",
             f"{what}, N = {n}: {total / pairs:.2f} events per pair collision, "
             f"{100 * counts.get('cell', 0) / total:.0f} % of the events cell crossings and "
             f"{100 * counts.get('stale', 0) / total:.0f} % stale predictions. Share of the compiled loop's samples "
             "(perf, cpu-clock) per function, inlined helpers counted in their callers:", "",
             "| function | share of the loop's samples |", "| --- | ---: |"]
    lines += [f"| `{name}` | {share:.1f} % |" for name, share in rows if share >= 0.5]
    lines.append(END)
    return "\n".join(lines)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], sys.argv[6])
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--system", choices=("disks", "friction"), default="disks", help="what to profile")
    ap.add_argument("--n", type=int, default=4096, help="spheres")
    ap.add_argument("--events", type=int, default=4_000_000, help="events profiled after the melt")
    ap.add_argument("--markdown", help="replace the profile section of this page (between its markers)")
    ap.add_argument("--instructions", type=int, default=0, metavar="K",
                    help="also print the K hottest machine instructions (needs objdump) and the share of push "
                         "instructions, the stack copies of call arguments")
    args = ap.parse_args()
    rows, counts, samples = profile(args.system, args.n, args.events)
    for name, share in rows:
        print(f"{share:6.1f} %  {name}")
    print("events in the window:", counts)
    if args.instructions:
        hot, pushes = instructions(*samples, args.instructions)
        print(f"push instructions (call arguments copied to the stack): {pushes:.1f} % of the samples")
        for share, address, text in hot:
            print(f"{share:6.2f} %  {address}  {text}")
    if args.markdown:
        import engine

        # made before the page is opened, so that the commit it names is a clean tree
        engine.replace_section(args.markdown, markdown(args.system, args.n, args.events, rows, counts), BEGIN, END)


if __name__ == "__main__":
    main()
