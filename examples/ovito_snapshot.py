"""Render one frame of a granframe run with OVITO (the figure of docs/user-guide/output-format.md).

    python examples/ovito_snapshot.py [--run RUN.h5] [--time 0.3] [--out docs/user-guide/ovito_snapshot.png]

Without ``--run`` it runs examples/periodic_box.toml (150 spheres, periodic 0.1 m box, friction) into a
temporary folder. The run is exported to GSD, imported with ovito.io.import_file and the frame nearest
``--time`` (s) is rendered from above with the Tachyon ray tracer, spheres at their true radius and
coloured by phase (grey rest, blue roll, red slip). Needs the granframe[viz] extra and a Vulkan driver
(Debian: apt-get install libvulkan1 mesa-vulkan-drivers, a software renderer that needs no GPU).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import granframe.config as C
import granframe.workflow as W
from granframe.io.export import export

ROOT = Path(__file__).resolve().parents[1]
#: phase → RGB, the colours of granframe plot (rest grey, roll tab:blue, slip tab:red)
COLOURS = np.array([[0.55, 0.55, 0.55], [0.122, 0.467, 0.706], [0.839, 0.153, 0.157]])


def render(gsd_path: Path, time: float, out: Path, size=(800, 800)) -> Path:
    from ovito.io import import_file
    from ovito.vis import TachyonRenderer, Viewport

    pipeline = import_file(str(gsd_path))
    times = [pipeline.compute(k).attributes["granframe/time"] for k in range(pipeline.source.num_frames)]
    frame = int(np.argmin(np.abs(np.asarray(times) - time)))

    def colour_by_phase(_frame, data):
        data.particles_.create_property("Color", data=COLOURS[np.asarray(data.particles["phase"])])

    pipeline.modifiers.append(colour_by_phase)
    pipeline.source.data.cell.vis.line_width = 0.0003  # m: a thin cell outline
    pipeline.add_to_scene()
    viewport = Viewport(type=Viewport.Type.Top)
    viewport.zoom_all(size)
    out.parent.mkdir(parents=True, exist_ok=True)
    viewport.render_image(size=size, filename=str(out), frame=frame, renderer=TachyonRenderer())
    print(f"wrote {out}: frame {frame} at t = {times[frame]:.4g} s of {gsd_path}")
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, help="granframe run file (default: run examples/periodic_box.toml)")
    parser.add_argument("--time", type=float, default=0.5, help="time of the frame to render, s")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "user-guide" / "ovito_snapshot.png")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run = args.run
        if run is None:
            run = W.run(C.load_config(ROOT / "examples" / "periodic_box.toml"), Path(tmp) / "periodic.h5", quiet=True)
        render(export(run, Path(tmp) / "run.gsd"), args.time, args.out)


if __name__ == "__main__":
    main()
