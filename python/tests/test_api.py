"""The Python API contract (docs/python.md): constructors, array shapes, dtypes and the [i, j, k]
indexing against the MAC convention, interpolation, point forces (momentum = F·dt), parameters,
errors, checkpoints (bitwise restore), reset, thread-count determinism, and that `step` releases
the GIL."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from conftest import SCENES, fiberflow, scene_dict, shrink, tiny_box


def test_constructors_agree_and_gallery_lists_every_scene():
    names = fiberflow.gallery()
    gallery = {"original-box", "hair-in-current", "hair-brush", "rope-drag", "rope-coil", "kelp-bed"}
    assert gallery | {"flapping-filament", "cavity"} <= set(names)
    a = fiberflow.load("cavity")
    b = fiberflow.Simulation.from_file(SCENES / "cavity.toml")
    c = fiberflow.Simulation.from_toml((SCENES / "cavity.toml").read_text())
    d = fiberflow.Simulation(scene_dict("cavity"))
    for s in (a, b, c, d):
        assert s.domain["resolution"] == (32, 32, 32)
        assert s.domain["dx"] == pytest.approx(0.1 / 32)
        lid = s.boundaries["y_max"]
        assert lid["type"] == "moving_wall" and lid["velocity"] == pytest.approx((0.1, 0.0, 0.0))
    assert a.scene == d.scene


def test_face_arrays_have_documented_shapes_dtypes_and_ijk_indexing():
    sim = fiberflow.Simulation(tiny_box(domain={"size": [0.06, 0.08, 0.1], "resolution": [6, 8, 10]}))
    fl = sim.fluid
    assert fl.u.shape == (7, 8, 10) and fl.v.shape == (6, 9, 10) and fl.w.shape == (6, 8, 11)
    assert fl.pressure.shape == (6, 8, 10)
    assert fl.cell_velocity().shape == (6, 8, 10, 3)
    for a in (fl.u, fl.v, fl.w, fl.pressure):
        assert a.dtype == np.float32 and a.flags["C_CONTIGUOUS"]
    # u[i, j, k] = i + 10 j + 100 k; sampling at the face position (i·dx, (j+½)dx, (k+½)dx)
    # must return exactly that value if the array is indexed [i, j, k] as documented.
    i, j, k = np.meshgrid(np.arange(7), np.arange(8), np.arange(10), indexing="ij")
    fl.u = (i + 10 * j + 100 * k).astype(np.float32)
    dx = sim.domain["dx"]
    pts = np.array([[3 * dx, 5.5 * dx, 2.5 * dx], [6 * dx, 0.5 * dx, 9.5 * dx]])
    got = fl.velocity_at(pts)[:, 0]
    assert got == pytest.approx([3 + 50 + 200, 6 + 0 + 900], rel=1e-6)
    # Cell velocity is the mean of the two faces.
    cv = fl.cell_velocity()
    assert cv[2, 3, 4, 0] == pytest.approx(0.5 * (2 + 3) + 30 + 400)
    with pytest.raises(ValueError, match="shape"):
        fl.v = np.zeros((6, 8, 10), dtype=np.float32)


def test_point_force_gives_momentum_f_dt_in_a_periodic_box():
    # Fully periodic box, no advection, no viscosity: the projection keeps the mean velocity, so
    # the fluid's momentum after one step is exactly the impulse F·dt of the force.
    periodic = {f: {"type": "periodic"} for f in ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")}
    sim = fiberflow.Simulation(tiny_box(boundaries=periodic, fluid={"viscosity": 0.0}, solver={"advection": "none"}))
    force = np.array([[2e-3, -1e-3, 5e-4]])
    sim.fluid.add_force([[0.031, 0.047, 0.022]], force)
    ke0 = sim.fluid.kinetic_energy
    sim.step()
    mom = np.array(sim.diagnostics()["momentum"])
    assert mom == pytest.approx(force[0] * sim.dt, rel=1e-4)
    assert sim.fluid.kinetic_energy > ke0
    assert sim.diagnostics()["max_divergence"] * sim.domain["dx"] < 1e-5 * np.abs(sim.fluid.u).max() + 1e-12


def test_parameters_are_settable_and_bad_values_raise_value_error():
    sim = fiberflow.Simulation(shrink(scene_dict("hair-in-current")))
    sim.viscosity = 2e-6
    assert sim.viscosity == pytest.approx(2e-6)
    sim.pressure_tolerance = 1e-6
    sim.pressure_solver = "pcg"
    assert sim.pressure_solver == "pcg"
    assert sim.inflow_speed == pytest.approx(0.05)
    sim.inflow_speed = 0.08
    assert sim.boundaries["x_min"]["speed"] == pytest.approx(0.08)
    sim.coupling_coefficient = 1e-4
    assert sim.coupling_coefficient == pytest.approx(1e-4)
    sim.fiber_stiffness = 1e-8
    assert sim.fiber_stiffness == pytest.approx(1e-8)
    sim.tracer_count = 123
    assert sim.tracers.count == 123 and sim.tracers.positions.shape == (123, 3)
    sim.dt = 0.01
    sim.step(2)
    assert sim.step_count == 2 and sim.time == pytest.approx(0.02)
    for name, bad in [("viscosity", -1.0), ("pressure_tolerance", 0.0), ("pressure_solver", "magic"),
                      ("inflow_speed", float("nan")), ("coupling_coefficient", -2.0), ("fiber_stiffness", -1.0),
                      ("tracer_count", -5), ("dt", 0.0)]:
        with pytest.raises(ValueError) as e:
            setattr(sim, name, bad)
        assert "\n" not in str(e.value)


def test_fiber_and_tracer_arrays():
    sim = fiberflow.Simulation(shrink(scene_dict("hair-in-current")))
    fb = sim.fibers
    assert fb.count == 25
    off = fb.offsets
    assert off.dtype == np.int64 and off.shape == (26,) and off[-1] == 25 * 16
    assert fb.positions.shape == (400, 3) and fb.positions.dtype == np.float32
    assert fb.velocities.shape == (400, 3) and fb.tension.shape == (400,)
    assert np.all(fb.positions[off[:-1], 2] == 0.0)  # roots on the floor
    assert sim.tracers.positions.shape == (500, 3) and sim.tracers.speeds.shape == (500,)
    sim.step(3)
    assert np.isfinite(fb.positions).all()
    assert np.allclose(fb.positions[off[:-1]], fiberflow.Simulation(shrink(scene_dict("hair-in-current"))).fibers.positions[off[:-1]])


def test_scene_error_is_a_value_error_with_one_line():
    with pytest.raises(fiberflow.SceneError) as e:
        fiberflow.Simulation(tiny_box(fluid={"viscosity": -1.0}))
    assert isinstance(e.value, ValueError)
    assert "fluid.viscosity" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(fiberflow.SceneError):
        fiberflow.load("no-such-scene")


def test_blow_up_raises_simulation_error():
    s = tiny_box(boundaries={"x_min": {"type": "inflow", "speed": 0.1}, "x_max": {"type": "outflow"}},
                 solver={"blowup_speed": 1e-3})
    sim = fiberflow.Simulation(s)
    with pytest.raises(fiberflow.SimulationError, match="diverged"):
        sim.step(3)


def _state(sim):  # type: ignore[no-untyped-def]
    return [sim.fluid.u, sim.fluid.v, sim.fluid.w, sim.fluid.pressure, sim.fibers.positions,
            sim.fibers.velocities, sim.tracers.positions]


def test_checkpoint_restore_is_bitwise_and_reset_goes_back():
    scene = shrink(scene_dict("rope-drag"), factor=3)
    sim = fiberflow.Simulation(scene)
    initial = _state(sim)
    sim.step(3)
    cp = sim.checkpoint()
    sim.step(4)
    a = _state(sim)
    sim.restore(cp)
    assert sim.step_count == 3
    sim.step(4)
    b = _state(sim)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    again = fiberflow.Simulation.from_checkpoint(cp)
    again.step(4)
    for x, y in zip(a, _state(again), strict=True):
        assert np.array_equal(x, y)
    sim.reset()
    assert sim.step_count == 0 and sim.time == 0.0
    for x, y in zip(initial, _state(sim), strict=True):
        assert np.array_equal(x, y)
    with pytest.raises(ValueError, match="checkpoint"):
        sim.restore(b"garbage")


def test_one_and_two_threads_give_bitwise_identical_results():
    scene = shrink(scene_dict("hair-in-current"))
    one = fiberflow.Simulation(scene, threads=1)
    two = fiberflow.Simulation(scene, threads=2)
    assert one.threads == 1 and two.threads == 2
    one.step(3)
    two.step(3)
    for x, y in zip(_state(one), _state(two), strict=True):
        assert np.array_equal(x, y)


def test_step_releases_the_gil():
    sim = fiberflow.Simulation(shrink(scene_dict("cavity"), factor=1, tracers=0))
    ticks = 0
    stop = False

    def spin() -> None:
        nonlocal ticks
        while not stop:
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=spin)
    t.start()
    try:
        t0 = time.perf_counter()
        sim.step(1)  # warm up, and the cost of one step
        steps = max(2, math.ceil(0.1 / (time.perf_counter() - t0)))
        before = ticks
        t0 = time.perf_counter()
        sim.step(steps)  # one call of about 0.1 s
        elapsed = time.perf_counter() - t0
        during = ticks - before
    finally:
        stop = True
        t.join()
    # With the GIL held the other thread could not tick at all during the call.
    assert elapsed > 0.02
    assert during >= 5, (during, elapsed)


def test_run_until_calls_back_every_k_steps():
    sim = fiberflow.Simulation(tiny_box())
    seen: list[int] = []
    n = sim.run(until=0.1, callback=lambda s: seen.append(s.step_count), every=3)
    assert n == 10 and sim.step_count == 10
    assert seen == [3, 6, 9, 10]


def test_a_damaged_checkpoint_is_refused_as_corrupt_never_resumed():
    sim = fiberflow.Simulation(tiny_box(domain={"size": [0.04, 0.04, 0.04], "resolution": [4, 4, 4]}))
    sim.step(2)
    good = sim.checkpoint()
    fiberflow.Simulation.from_checkpoint(good)
    scene_at = good.index(b'"domain"')
    # Every bit of the header, the embedded scene's first bytes and the checksum; a dense sample elsewhere.
    bits = set(range(0, 28 * 8)) | set(range(scene_at * 8, (scene_at + 16) * 8)) | set(range((len(good) - 4) * 8, len(good) * 8))
    bits |= set(range(0, len(good) * 8, 13))
    for bit in sorted(bits):
        bad = bytearray(good)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(ValueError) as e:
            fiberflow.Simulation.from_checkpoint(bytes(bad), source="run/checkpoint.bin")
        msg = str(e.value)
        assert not isinstance(e.value, fiberflow.SceneError), (bit, msg)
        assert "\n" not in msg
        if bit >= 16 * 8:
            assert msg.startswith("checkpoint run/checkpoint.bin is corrupt: "), (bit, msg)
        with pytest.raises(ValueError):
            sim.restore(bytes(bad))
    for bad in (good[:-1], good[: len(good) // 2], good + b"\0"):  # type: ignore[assignment]
        with pytest.raises(ValueError, match="is corrupt"):
            fiberflow.Simulation.from_checkpoint(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="is corrupt: checksum mismatch"):
        bad = bytearray(good)
        bad[scene_at + 3] ^= 0x20
        fiberflow.Simulation.from_checkpoint(bytes(bad))
    assert sim.step_count == 2  # the refused restores left the state alone


def _steps_for(sim, seconds: float) -> int:  # type: ignore[no-untyped-def]
    """How many steps of ``sim`` take about ``seconds``: timed after two warm-up steps (the first
    steps allocate), over at least 0.1 s so that a fast step is not mistimed."""
    sim.step(2)
    n, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < 0.1:
        sim.step(1)
        n += 1
    return max(10, int(seconds * n / elapsed))


def test_ctrl_c_stops_a_long_step_between_steps():
    import os
    import signal

    sim = fiberflow.Simulation(shrink(scene_dict("cavity"), factor=2, tracers=0))
    n = 100 * _steps_for(sim, 1.0)  # ~100 s uninterrupted
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        sim.step(n)
    elapsed = time.perf_counter() - t0
    timer.join()
    assert elapsed < 3.0, elapsed
    done = sim.step_count
    assert 2 < done < n + 2
    sim.step(1)  # whole steps only: the simulation carries on
    assert sim.step_count == done + 1


def test_a_second_thread_during_a_step_gets_simulation_is_busy():
    sim = fiberflow.Simulation(shrink(scene_dict("cavity"), factor=2, tracers=0))
    n = _steps_for(sim, 1.5)
    probes = {
        "time": lambda: sim.time,
        "dt=": lambda: setattr(sim, "dt", sim.dt),
        "fluid.u": lambda: sim.fluid.u,
        "fluid.u=": lambda: setattr(sim.fluid, "u", np.zeros((17, 16, 16), np.float32)),
        "fibers.count": lambda: sim.fibers.count,
        "step": lambda: sim.step(1),
        "checkpoint": lambda: sim.checkpoint(),
    }
    busy: dict[str, str] = {}
    worker = threading.Thread(target=sim.step, args=(n,))
    worker.start()
    try:
        deadline = time.perf_counter() + 10
        while worker.is_alive() and len(busy) < len(probes) and time.perf_counter() < deadline:
            for name, probe in probes.items():
                if name not in busy:
                    try:
                        probe()
                    except RuntimeError as e:
                        busy[name] = str(e)
            time.sleep(0.002)
    finally:
        worker.join()
    assert set(busy) == set(probes), busy
    for msg in busy.values():
        assert msg.startswith("simulation is busy: ") and "borrowed" not in msg


def test_dt_and_parameters_that_do_not_fit_float32_are_refused():
    sim = fiberflow.Simulation(tiny_box())
    for bad in (1e-300, 1e300, -0.01, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="dt must be"):
            sim.dt = bad
    assert sim.dt == 0.01
    for name in ("viscosity", "coupling_coefficient", "fiber_stiffness"):
        with pytest.raises(ValueError, match=name):
            setattr(sim, name, 1e300)
    sim.step()


def test_numpy_scalars_and_arrays_in_a_dict_scene_are_accepted():
    plain = fiberflow.Simulation(tiny_box(fluid={"viscosity": 2e-6}))
    numpy_valued = fiberflow.Simulation(tiny_box(
        domain={"size": np.array([0.08, 0.08, 0.08]), "resolution": [np.int64(8), np.int32(8), 8]},
        fluid={"viscosity": np.float32(2e-6)},
        time={"dt": np.float64(0.01), "end": 0.1},
    ))
    assert numpy_valued.domain == plain.domain
    assert numpy_valued.viscosity == pytest.approx(2e-6)
    with pytest.raises(TypeError, match="not a number"):
        fiberflow.Simulation(tiny_box(fluid={"viscosity": object()}))


def test_array_arguments_of_the_wrong_shape_or_kind_name_the_attribute_and_the_shape():
    sim = fiberflow.Simulation(tiny_box())
    fl = sim.fluid
    for bad, got in [(np.zeros((9, 8)), "shape [9, 8]"), (np.zeros((9, 8, 8, 1)), "shape [9, 8, 8, 1]"),
                     ("abc", "str"), ([[1.0, 2.0], [3.0]], "list")]:
        with pytest.raises(ValueError) as e:
            fl.u = bad  # type: ignore[assignment]
        msg = str(e.value)
        assert msg.startswith("fluid.u must be a float32 array of shape (9, 8, 8)") and got in msg, msg
        assert "PyArray" not in msg and "\n" not in msg
    fl.w = np.ones((8, 8, 9), dtype=np.int64)  # any numeric dtype converts
    with pytest.raises(ValueError, match=r"velocity_at: points must be a float array of shape \(n, 3\)"):
        fl.velocity_at(np.zeros(3))
    with pytest.raises(ValueError, match=r"add_force: forces must be a float array of shape \(n, 3\)"):
        fl.add_force([[0.01, 0.01, 0.01]], [[1.0, 2.0]])


def test_velocity_at_and_add_force_refuse_non_finite_points():
    fl = fiberflow.Simulation(tiny_box()).fluid
    for p in ([np.nan, 0.01, 0.01], [0.01, np.inf, 0.01], [1e300, 0.01, 0.01]):
        with pytest.raises(ValueError, match="must be finite"):
            fl.velocity_at([[0.02, 0.02, 0.02], p])
        with pytest.raises(ValueError, match="must be finite"):
            fl.add_force([p], [[1e-3, 0.0, 0.0]])
    assert fl.velocity_at([[0.02, 0.02, 0.02]]).shape == (1, 3)


def test_float32_values_reach_python_as_their_shortest_decimal():
    # 0.005 and 0.24 are not float32 numbers: the nearest are 0.004999999888 and 0.2399999946.
    sim = fiberflow.Simulation(tiny_box(domain={"size": [0.04, 0.04, 0.04], "resolution": [8, 8, 8]},
                                        time={"dt": 0.01, "end": 0.3}))
    sim.step(24)
    assert repr(sim.domain["dx"]) == "0.005" and sim.summary()["dx"] == 0.005
    assert repr(sim.time) == str(np.float32(sim.time)) == repr(sim.diagnostics()["time"]) == "0.24"
    assert abs(sim.time - 0.24) < 1e-6 and np.float32(sim.time) == np.float32(0.24)
    assert sim.domain["size"] == (0.04, 0.04, 0.04)


def test_in_contact_flags_the_fiber_particles_touching_a_contact_in_the_last_step():
    scene = shrink(scene_dict("hair-in-current"))
    off = fiberflow.Simulation(scene).fibers.offsets
    scene["contact"] = {"enabled": True}
    sim = fiberflow.Simulation(scene)
    flags = sim.fibers.in_contact
    assert flags.dtype == np.bool_ and flags.shape == (400,) and not flags.any()
    sim.step(1)
    flags = sim.fibers.in_contact
    # The roots sit on the floor (within a radius of it); the strands' tips stand free.
    assert flags[off[:-1]].all() and not flags[off[1:] - 1].any()
