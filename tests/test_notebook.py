"""examples/quickstart.ipynb executed as a notebook (nbclient, an IPython kernel of this interpreter)."""

from pathlib import Path

import nbformat
import numpy as np
from nbclient import NotebookClient

from granframe.io import h5md

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "quickstart.ipynb"


def test_quickstart_notebook_executes(tmp_path, monkeypatch):
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend, so figures become outputs
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [out for cell in nb.cells if cell.cell_type == "code" for out in cell.outputs]
    assert not [out for out in outputs if out.output_type == "error"]
    text = "".join(out.get("text", "") for out in outputs if out.output_type == "stream")
    assert "identical trajectory: True" in text
    figures = sum("image/png" in out.get("data", {}) for out in outputs if out.output_type == "display_data")
    assert figures == sum("plt.show()" in cell.source for cell in nb.cells if cell.cell_type == "code") == 3
    obs = h5md.read_observables(tmp_path / "quickstart.h5")
    assert obs["phase/rest"][-1] == 60
    np.testing.assert_allclose(obs["energy/balance"], 0.0, atol=1e-12 * obs["energy/kinetic"][0])
