"""Every shipped example (examples/*.toml, the sweep's runs, the paper's scenarios) is a run that
``granframe run`` accepts: its output estimate is under the default output limit and it writes a
sensible number of frames. Nothing is run (cost: < 1 s).

A run that ends only when every sphere rests has no foreseeable end; it is estimated as if it lasted
``REST_HORIZON`` s, ten times the longest time to rest the paper reports (8.64 s, N = 500)."""

from pathlib import Path

import attrs
import pytest

from granframe.config import OutputConfig, load_config, parse_toml
from granframe.paper.scenarios import NAMES, text
from granframe.workflow import expand
from granframe.workflow.cadence import check_output_volume, estimate_bytes, sample_counts

ROOT = Path(__file__).resolve().parents[1]
REST_HORIZON = 100.0  #: s
#: frames a sensible run file holds: enough to plot or animate, far fewer than the events
FRAMES = (20, 20_000)


def _shipped():
    """(name, config data) of every shipped run; a sweep file gives each of its runs."""
    out = [(f"scenario {name}", parse_toml(text(name), name)) for name in NAMES]
    for path in sorted((ROOT / "examples").rglob("*.toml")):
        data = parse_toml(path.read_text(), str(path))
        if "sweep" in data:
            out += [(f"{path.name} {spec.name}", parse_toml(spec.config_text, spec.name)) for spec in expand(data)]
        else:
            out.append((path.name, data))
    return out


SHIPPED = _shipped()


@pytest.mark.parametrize("name, data", SHIPPED, ids=[name for name, _ in SHIPPED])
def test_shipped_run_is_accepted_and_writes_a_sensible_volume(name, data, tmp_path):
    cfg = load_config(data)
    check_output_volume(cfg, tmp_path / "run.h5")  # what `granframe run` does before it starts
    if cfg.run.until is None:
        cfg = attrs.evolve(cfg, run=attrs.evolve(cfg.run, until=REST_HORIZON))
    need = estimate_bytes(cfg)
    assert need < OutputConfig().max_bytes, f"{name}: about {need / 1e9:.1f} GB"
    frames = sample_counts(cfg)[1]
    assert FRAMES[0] <= frames <= FRAMES[1], f"{name}: {frames} frames"


def test_the_frictionless_scenarios_would_be_refused_at_a_linear_cadence(tmp_path):
    """The guard these examples satisfy is real: the same run with frames every 10 ms is refused."""
    from granframe.workflow.cadence import OutputVolumeError

    data = parse_toml(text("no_friction"), "no_friction")
    data["output"] = {"every": 0.01}
    with pytest.raises(OutputVolumeError, match="output.max_bytes"):
        check_output_volume(load_config(data), tmp_path / "run.h5")
