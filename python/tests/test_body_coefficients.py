"""The drag and lift coefficients of a body, read from the bindings: ``sim.coefficients`` on the
gallery's cylinder is ``2F/(ρU²D·span)`` of the force in ``diagnostics()["fiber_force"]``, along
the stream and across it, and refuses a body without a lift direction or a fiber without a force."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import fiberflow, scene_dict

RHO, U, D, SPAN = 1000.0, 0.01, 0.012, 0.002  # the scene's water, stream, cylinder and depth


def test_coefficients_are_the_ring_force_over_the_dynamic_pressure_on_its_frontal_area() -> None:
    scene = scene_dict("cylinder-wake")
    del scene["tracers"]
    sim = fiberflow.Simulation(scene)
    with pytest.raises(ValueError, match="no step yet"):
        sim.coefficients(0, speed=U, diameter=D, span=SPAN)
    sim.step(20)
    fx, fy, _ = sim.diagnostics()["fiber_force"][0]
    cd, cl = sim.coefficients(0, speed=U, diameter=D, span=SPAN)
    q = 0.5 * RHO * U**2 * D * SPAN
    assert cd == pytest.approx(fx / q, rel=1e-12) and cl == pytest.approx(fy / q, rel=1e-12, abs=1e-12)
    # The stream along x starting past the fixed cylinder: the drag points downstream, the lift
    # of the still symmetric wake is small.
    assert cd > 0.0 and abs(cl) < 0.2 * cd
    # The same force seen with the stream along y (lift along axis × stream = −x).
    cd_y, cl_y = sim.coefficients(0, speed=U, diameter=D, span=SPAN, stream=(0.0, 2.0, 0.0))
    np.testing.assert_allclose([cd_y, cl_y], [fy / q, -fx / q], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="axis"):
        sim.coefficients(0, speed=U, diameter=D, span=SPAN, axis=(1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="speed"):
        sim.coefficients(0, speed=0.0, diameter=D, span=SPAN)
    with pytest.raises(ValueError, match="no fiber 1"):
        sim.coefficients(1, speed=U, diameter=D, span=SPAN)
