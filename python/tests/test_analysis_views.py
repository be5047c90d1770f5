"""Analysis views of a running simulation: the cell-centred vorticity, divergence and Q-criterion
against analytic fields (solid-body rotation: ω = 2Ω ẑ, Q = Ω²; a linear strain: Q = −a²; a
projected field: ∇·u ≈ 0), per-fiber views as slices of the contiguous arrays, and fibers added
and removed between steps with the simulation still stepping and checkpointing."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import fiberflow, tiny_box

STRAND = {"type": "strand", "start": [0.04, 0.04, 0.01], "direction": [0, 0, 1], "length": 0.05, "particles": 11}


def _set_faces(sim: fiberflow.Simulation, f) -> None:  # type: ignore[no-untyped-def]
    """Each face component from ``f(x, y, z) -> (u, v, w)`` at its face position."""
    dx = sim.domain["dx"]
    fl = sim.fluid
    for axis, name in enumerate("uvw"):
        shape = getattr(fl, name).shape
        idx = np.meshgrid(*[np.arange(n, dtype=np.float64) for n in shape], indexing="ij")
        pos = [(idx[a] + (0.0 if a == axis else 0.5)) * dx for a in range(3)]
        setattr(fl, name, np.asarray(f(*pos)[axis], dtype=np.float32))


def test_solid_body_rotation_has_vorticity_two_omega_and_q_omega_squared():
    sim = fiberflow.Simulation(tiny_box())
    om, c = 3.0, 0.04
    _set_faces(sim, lambda x, y, z: (-om * (y - c), om * (x - c), 0 * z))
    w = sim.fluid.vorticity()
    assert w.shape == (8, 8, 8, 3) and w.dtype == np.float32
    assert np.abs(w[..., :2]).max() < 1e-4
    assert w[..., 2] == pytest.approx(np.full((8, 8, 8), 2 * om), rel=1e-4)
    assert sim.fluid.q_criterion() == pytest.approx(np.full((8, 8, 8), om * om), rel=1e-3)
    assert np.abs(sim.fluid.divergence()).max() < 1e-3


def test_linear_strain_has_negative_q_and_no_vorticity():
    sim = fiberflow.Simulation(tiny_box())
    a = 2.0
    _set_faces(sim, lambda x, y, z: (a * x, -a * y, 0 * z))
    assert np.abs(sim.fluid.vorticity()).max() < 1e-4
    assert sim.fluid.q_criterion() == pytest.approx(np.full((8, 8, 8), -a * a), rel=1e-3)


def test_a_projected_field_has_divergence_at_round_off():
    sim = fiberflow.load("cavity")
    sim.step(3)
    div = sim.fluid.divergence()
    assert div.shape == (32, 32, 32)
    umax = np.abs(sim.fluid.cell_velocity()).max()
    assert umax > 0.01
    assert np.abs(div).max() * sim.domain["dx"] / umax < 1e-4
    with pytest.raises(ValueError, match="unknown cell field"):
        sim.fluid.cell_field("enstrophy")


def test_fiber_views_are_slices_of_the_contiguous_arrays():
    sim = fiberflow.Simulation(tiny_box(fibers=[STRAND, dict(STRAND, start=[0.02, 0.02, 0.01], particles=6)]))
    fibers = sim.fibers
    assert len(fibers) == 2 and [f.index for f in fibers] == [0, 1]
    o = fibers.offsets
    second = fibers[-1]
    assert np.array_equal(second.positions, fibers.positions[o[1] : o[2]])
    assert np.array_equal(second.velocities, fibers.velocities[o[1] : o[2]])
    assert np.array_equal(second.tension, fibers.tension[o[1] : o[2]])
    assert np.array_equal(second.tip, fibers.positions[o[2] - 1])
    assert fibers[0].length == pytest.approx(0.05, rel=1e-5)
    with pytest.raises(IndexError, match="out of range"):
        fibers[2]


def test_fibers_added_and_removed_between_steps_keep_the_run_consistent():
    sim = fiberflow.Simulation(tiny_box(fibers=[STRAND]))
    sim.step(2)
    n0 = sim.fibers.particle_count
    assert sim.add_fibers(dict(STRAND, start=np.array([0.02, 0.06, 0.01]))) == 2
    assert sim.fibers.particle_count == n0 + 11
    assert sim.fibers[1].positions[0] == pytest.approx([0.02, 0.06, 0.01])
    sim.step(2)
    saved = sim.checkpoint()
    sim.step(1)
    after = sim.fibers.positions
    sim.restore(saved)
    sim.step(1)
    assert np.array_equal(sim.fibers.positions, after)
    first_tip = sim.fibers[1].tip
    sim.remove_fiber(0)
    assert len(sim.fibers) == 1 and sim.fibers.particle_count == 11
    assert np.array_equal(sim.fibers[0].tip, first_tip)
    sim.step(2)
    with pytest.raises(ValueError, match="no fiber 5"):
        sim.remove_fiber(5)
    with pytest.raises(fiberflow.SceneError, match="particles"):
        sim.add_fibers(dict(STRAND, particles=1))
