"""Progress bars on thermalisation and export: reported in parts, the same trajectory, silent off a terminal."""

import io

import numpy as np

import granframe.workflow as W
from granframe.initial import lattice_state, thermalize
from granframe.io import export as E
from granframe.physics.boundary import Walls
from granframe.workflow.progress import FractionBar


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_thermalisation_reports_progress_without_changing_the_state():
    start = lattice_state(40, size=(0.06, 0.06), seed=3)
    fractions = []
    plain = thermalize(start, Walls((0.06, 0.06)), 50)
    watched = thermalize(start, Walls((0.06, 0.06)), 50, progress=fractions.append, progress_events=97)
    np.testing.assert_array_equal(watched.table, plain.table)  # bit for bit
    assert len(fractions) > 10 and fractions[-1] == 1.0 and fractions == sorted(fractions)


def test_fraction_bar_shows_on_a_terminal_only():
    tty, pipe = Terminal(), io.StringIO()
    with FractionBar("thermalise", stream=tty) as a, FractionBar("thermalise", stream=pipe) as b, \
            FractionBar("thermalise", quiet=True, stream=Terminal()) as c:
        for bar in (a, b, c):
            bar(0.5)
    assert "thermalise" in tty.getvalue() and "50%" in tty.getvalue() and pipe.getvalue() == ""


def test_export_bar_counts_frames_on_a_terminal(tmp_path, monkeypatch):
    cfg = {"particles": {"n": 6, "initial": {"kind": "lattice"}}, "boundary": {"type": "walls", "size": [0.03, 0.03]},
           "run": {"until": 0.2}, "output": {"every": 0.05}}
    run = W.run(cfg, tmp_path / "r.h5", quiet=True)
    err = Terminal()
    monkeypatch.setattr(E.sys, "stderr", err)
    E.export(run, tmp_path / "r.gsd", quiet=False)
    assert "export gsd" in err.getvalue() and "/5 " in err.getvalue()  # 5 frames to write
    quiet = Terminal()
    monkeypatch.setattr(E.sys, "stderr", quiet)
    E.export(run, tmp_path / "q.gsd", quiet=True)
    assert quiet.getvalue() == ""
