"""Boxes far larger than the spheres: refused where float64 cannot resolve a contact, simulated otherwise.

A box of 1e300 m used to end in a bare ``OverflowError`` (the cell count does not fit an int64);
now it is a one-line ``ValueError`` naming the size, for walls and periodic boxes alike. A large box
that positions still resolve gets a cell grid of bounded size (cells wider than a diameter), and its
physics is unchanged: a free sphere meets the far wall when the closed form says. Cost: ~5 s.
"""

import re

import pytest

import granframe as gf

from conftest import A


@pytest.mark.parametrize("boundary", [gf.Walls, gf.Periodic])
@pytest.mark.parametrize("size", [(1e300, 0.1), (0.1, 1e300), (1e300, 1e300), (1e7, 1e7)])
def test_unresolvable_box_is_a_clear_error(boundary, size):
    state = gf.State([[0.05, 0.05]], [[0.1, 0.0]], radius=A)
    axis = "Lx" if size[0] > 1.0 else "Ly"
    value = re.escape(repr(size[0 if axis == "Lx" else 1]))
    with pytest.raises(ValueError, match=rf"{boundary.__name__}\.size: {axis} = {value} m is out of range: at most "
                                         r".* m \(100000 contact distances"):
        gf.Simulation(state, gf.ConstantRestitution(), gf.NoSubstrate(), boundary(size))


def test_large_box_has_a_bounded_grid_and_exact_physics():
    """A 200 m box for one 5 mm sphere: 4e4 contact distances, 1.6e9 cells of one diameter; the grid is
    bounded, and the sphere reaches the wall x = L − a after (L − a − x0)/v."""
    side, x0, v = 200.0, 1.0, 50.0
    sim = gf.Simulation(gf.State([[x0, 100.0]], [[v, 0.0]], radius=A), gf.ConstantRestitution(), gf.NoSubstrate(),
                        gf.Walls((side, side)))
    assert sim.scheduler.cell_head.size <= 2**22
    t_wall = (side - A - x0) / v
    sim.run(until=1.5 * t_wall)
    assert sim.event_counts["wall"] == 1
    assert sim.state.positions[0, 0] == pytest.approx(side - A - v * 0.5 * t_wall, rel=1e-12)
    assert sim.state.velocities[0, 0] == -v
