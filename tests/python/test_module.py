"""The Python module `matpoint` (src/python/matpoint_module.cpp), every call of its README section.

Run by ctest (tests/CMakeLists.txt) as `/usr/bin/python3 -m pytest tests/python` with
PYTHONPATH=build/python, MATPOINT_BINARY (the CLI, for the bit-for-bit comparisons) and
MATPOINT_SOURCE_DIR set.
"""
import copy
import json
import os
import signal
import subprocess
import threading
import time

import h5py
import numpy as np
import pytest

import matpoint

SOURCE = os.environ.get("MATPOINT_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
BINARY = os.environ.get("MATPOINT_BINARY", os.path.join(SOURCE, "build", "matpoint"))

# A 2D jelly block dropped on the floor: 512 particles, about 120 steps per 0.1 s.
JELLY = {
    "dim": 2,
    "domain": {"min": [0, 0], "max": [0.5, 0.5]},
    "dx": 0.025,
    "gravity": [0, -9.81],
    "end_time": 0.1,
    "frame_rate": 50,
    "bodies": [{"name": "jelly", "material": "jelly", "particles_per_cell": 4,
                "shape": {"type": "box", "min": [0.15, 0.1], "max": [0.35, 0.3]}}],
}


def write_scene(tmp_path, scene, name="scene.json"):
    path = tmp_path / name
    path.write_text(json.dumps(scene))
    return str(path)


def cli(*args, expect=0):
    p = subprocess.run([BINARY, *args], capture_output=True, text=True)
    assert p.returncode == expect, p.stderr
    return p


def cache_datasets(path):
    """Every frame's datasets and the root attributes of a particles.h5 (wall times are not in it)."""
    out = {}
    with h5py.File(path, "r") as f:
        for k, v in f.attrs.items():
            out["attr/" + k] = v
        for name, g in f["frames"].items():
            out[name + "/time"] = g.attrs["time"]
            for d, ds in g.items():
                out[name + "/" + d] = ds[()]
    return out


def assert_same_cache(a, b):
    da, db = cache_datasets(a), cache_datasets(b)
    assert sorted(da) == sorted(db)
    for k in da:
        x, y = np.asarray(da[k]), np.asarray(db[k])
        assert x.dtype == y.dtype and x.shape == y.shape, k
        if x.dtype == object:  # the names (variable-length strings)
            assert x.tolist() == y.tolist(), k
        else:
            assert x.tobytes() == y.tobytes(), k  # bit for bit


# ---- Simulation: loading, validation ------------------------------------------------------------

def test_loads_a_scene_file_and_a_dict_with_overrides():
    path = os.path.join(SOURCE, "scenes", "jelly_drop_2d.json")
    sim = matpoint.Simulation(path, set={"/dx": 0.02}, threads=1)
    assert sim.dim == 2 and sim.dx == pytest.approx(0.02) and sim.time == 0.0 and sim.precision == "double"
    assert sim.scene["dx"] == 0.02 and sim.name == "jelly_drop_2d"
    d = matpoint.Simulation(JELLY, set={"/bodies/0/particles_per_cell": 9})
    assert len(d) == 8 * 8 * 9 and d.bodies == ["jelly"] and d.materials == ["jelly"] and d.name == "scene"
    # The CLI's list form of --set is taken too.
    assert len(matpoint.Simulation(JELLY, set=["/bodies/0/particles_per_cell=1"])) == 64


def test_bad_input_raises_input_error_with_the_cli_message(tmp_path):
    path = write_scene(tmp_path, JELLY)
    for override, fragment in [({"/dx": -1}, "/dx: expected a positive number, got -1"),
                               ({"/bodies/0/material": "lava"}, '/bodies/0/material: unknown material "lava"'),
                               ({"/kernal": "cubic"}, '/kernal: unknown key "kernal"'),
                               ({"/bodies/0/shape/max": [0.35, 0.9]}, "beyond it by 0.4 m above in y")]:
        with pytest.raises(matpoint.InputError) as e:
            matpoint.Simulation(path, set=override)
        message = str(e.value)
        assert message.startswith(path + ": ") and fragment in message
        key, value = next(iter(override.items()))
        # The CLI says the same, as its one line "matpoint: error: MESSAGE".
        p = cli("run", path, "--set", key + "=" + json.dumps(value), "--out", str(tmp_path / "bad"), expect=2)
        assert p.stderr.strip().splitlines() == ["matpoint: error: " + message]
        assert isinstance(e.value, ValueError)
    with pytest.raises(matpoint.InputError, match="<dict>: /dim: expected 2 or 3, got 4"):
        matpoint.Simulation({**JELLY, "dim": 4})
    with pytest.raises(matpoint.InputError, match="no_such.json"):
        matpoint.Simulation(str(tmp_path / "no_such.json"))
    with pytest.raises(ValueError):  # JSON has no NaN
        matpoint.Simulation(JELLY, set={"/dx": float("nan")})


# ---- stepping -----------------------------------------------------------------------------------

def test_step_and_advance_to_land_on_the_time_and_call_progress():
    sim = matpoint.Simulation(JELLY, threads=1)
    dt = sim.dt
    assert sim.step() == pytest.approx(dt) and sim.time == pytest.approx(dt) and sim.step_index == 1
    seen = []
    s = sim.advance_to(0.05, progress=lambda x: seen.append((x.time, x.step_index)))
    assert sim.time == 0.05 and s["steps"] == len(seen) > 10 and seen[-1] == (0.05, sim.step_index)
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))
    assert s["dt_min"] <= s["dt_max"] <= dt * 1.0001
    # progress returning False stops after that step.
    stopped = sim.advance_to(0.1, progress=lambda x: x.step_index < seen[-1][1] + 3)
    assert stopped["steps"] == 3 and sim.time < 0.1
    # The block fell under gravity, its mass is kept.
    assert sim.totals()["momentum"][1] < 0
    assert sim.totals()["mass"] == pytest.approx(float(np.sum(sim.particles["mass"])))


def test_advance_to_is_the_cli_run_bit_for_bit_and_the_same_for_any_thread_count(tmp_path):
    path = write_scene(tmp_path, JELLY)
    cli("run", path, "--out", str(tmp_path / "cli"), "--quiet")
    last = matpoint.open_cache(str(tmp_path / "cli")).frame(-1)
    for threads in (1, 2):
        sim = matpoint.Simulation(path, threads=threads)
        for f in range(1, 6):  # frame by frame, as the CLI's run
            sim.advance_to(f / 50.0)
        p = sim.particles
        order = np.argsort(p["id"])
        assert p["position"][order].astype(np.float64).tobytes() == last["position"].tobytes()
        assert p["velocity"][order].astype(np.float64).tobytes() == last["velocity"].tobytes()


def test_float_scenes_give_float32_views():
    sim = matpoint.Simulation(JELLY, set={"/solver": {"precision": "float"}})
    assert sim.precision == "float"
    assert sim.particles["position"].dtype == np.float32 and sim.particles["F"].dtype == np.float32
    sim.advance_to(0.01)
    assert np.all(np.isfinite(sim.particles["velocity"]))


def test_simulation_error_names_the_particle():
    blowup = copy.deepcopy(JELLY)  # fixed dt 20x the sound-speed limit (tests/app's blow-up)
    blowup["solver"] = {"dt": 2e-3}
    blowup["bodies"][0]["material"] = {"model": "neo_hookean", "density": 1000, "youngs_modulus": 1e7, "poisson_ratio": 0.3}
    sim = matpoint.Simulation(blowup)
    with pytest.raises(matpoint.SimulationError, match="particle"):
        sim.advance_to(1.0)


# ---- particle views ---------------------------------------------------------------------------

def test_particle_views_are_zero_copy_and_read_only_where_not_state_a_script_sets():
    sim = matpoint.Simulation(JELLY)
    p = sim.particles
    assert set(p.keys()) == {"position", "velocity", "mass", "J", "F", "C", "material", "body", "id"}
    assert len(p) == 9 and "F" in p and "plastic" not in p and list(p) == p.keys()
    x = p["position"]
    assert x.shape == (len(sim), 2) and x.dtype == np.float64 and not x.flags.owndata
    # Two views share the simulation's memory (no copy each time).
    assert np.shares_memory(x, sim.particles["position"])
    assert p["F"].shape == (len(sim), 2, 2) and np.allclose(p["F"], np.eye(2))
    assert p["C"].shape == (len(sim), 2, 2)
    assert p["material"].dtype == np.int32 and p["id"].dtype == np.int64
    assert sorted(p["id"]) == list(range(len(sim)))
    for key in ("mass", "J", "F", "material", "body", "id"):
        with pytest.raises(ValueError):
            p[key][0] = 1
    with pytest.raises(KeyError, match="stores: position"):
        p["plastic"]
    # Many views read between steps (a script polling): the dead ones are forgotten, the live kept.
    live = [p["J"] for _ in range(300)]
    for _ in range(1000):
        p["position"].sum()
    before = live[-1].copy()
    sim.step()
    assert all(v.tobytes() == before.tobytes() and not v.flags.writeable for v in live)
    del live
    # Views keep the simulation alive.
    v = matpoint.Simulation(JELLY).particles["velocity"]
    assert v.shape[1] == 2 and v.sum() == 0
    # F as Eigen stores it, column-major: element [i, r, c] at r * 8 + c * 16 bytes into particle i.
    assert p["F"].strides == (32, 8, 16)
    sim.advance_to(0.2)  # on the floor since 0.14 s: deformed
    F = sim.particles["F"]
    assert np.all(np.linalg.det(F) > 0) and not np.allclose(F, np.eye(2))


def test_a_view_kept_across_a_step_is_detached_as_it_was():
    sim = matpoint.Simulation(JELLY)
    sim.advance_to(0.02)
    kept = sim.particles["position"]
    before = kept.copy()
    sim.step()
    assert kept.tobytes() == before.tobytes()  # the particles as they were, still readable
    assert not kept.flags.writeable
    with pytest.raises(ValueError):
        kept[0, 0] = 0.0
    now = sim.particles["position"]
    assert not np.shares_memory(now, kept) and now.tobytes() != before.tobytes() and now.flags.writeable
    # Two views of one attribute share the memory they keep: either may go first.
    a, b = sim.particles["velocity"], sim.particles["velocity"][:10]
    va = a.copy()
    sim.step()
    del a
    junk = [np.full(len(va) * 2, 7.0) for _ in range(20)]  # reuse freed memory, if any was freed
    assert b.tobytes() == va[:10].tobytes()
    del junk


def test_a_script_steers_a_block_through_the_writable_views():
    sim = matpoint.Simulation(JELLY, set={"/gravity": [0, 0]})
    for _ in range(20):
        v = sim.particles["velocity"]
        v[:] = [0.5, 0.0]  # the script moves the block at 0.5 m/s to the right
        del v
        sim.step()
    x = sim.particles["position"]
    travelled = float(np.mean(x[:, 0])) - 0.25
    assert travelled == pytest.approx(0.5 * sim.time, rel=0.02)
    # A teleport: the whole block up by 0.1 m, where the grid follows it.
    y0 = float(np.mean(x[:, 1]))
    x[:, 1] += 0.1
    del x
    sim.step()
    assert float(np.mean(sim.particles["position"][:, 1])) == pytest.approx(y0 + 0.1, abs=0.01)


def test_energy_check_counts_the_scripts_work():
    # The energy check (Simulation::check_step) would call the script's push a blow-up if the
    # work done through the views did not raise its bound.
    sim = matpoint.Simulation(JELLY, set={"/gravity": [0, 0]})
    sim.step()
    v = sim.particles["velocity"]
    v[:] = [3.0, 0.0]
    del v
    sim.advance_to(0.05)
    assert sim.totals()["momentum"][0] > 0


# ---- threads, GIL, Ctrl-C ----------------------------------------------------------------------

def test_the_gil_is_released_while_stepping():
    sim = matpoint.Simulation(JELLY, set={"/bodies/0/particles_per_cell": 9, "/dx": 0.0025}, threads=1)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    sim.step()  # one long step (57,600 particles) with no callback: the counter must run during it
    took = time.perf_counter() - start
    done.set()
    t.join()
    during = [k for k in ticks if start < k < start + took]
    assert took > 0.005 and len(during) >= 2


def test_ctrl_c_stops_after_the_step_in_progress():
    sim = matpoint.Simulation(JELLY, threads=1)
    timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sim.advance_to(1e3)
    timer.join()
    t = sim.time
    assert 0 < t < 1e3
    sim.step()  # the simulation is whole: it steps on
    assert sim.time > t


# ---- run and open_cache ------------------------------------------------------------------------

def test_run_writes_the_clis_cache_bit_for_bit(tmp_path):
    path = write_scene(tmp_path, JELLY)
    cli("run", path, "--out", str(tmp_path / "cli"), "--set", "/dx=0.02", "--quiet")
    cache = matpoint.run(path, out=str(tmp_path / "py"), set={"/dx": 0.02})
    assert_same_cache(str(tmp_path / "cli" / "particles.h5"), str(tmp_path / "py" / "particles.h5"))
    assert (tmp_path / "py" / "particles.xdmf").read_text() == (tmp_path / "cli" / "particles.xdmf").read_text()
    assert len(cache) == 6
    # A dict scene runs the same (named "scene", as scene.json is).
    matpoint.run(dict(JELLY, dx=0.02), out=str(tmp_path / "dict"))
    assert_same_cache(str(tmp_path / "cli" / "particles.h5"), str(tmp_path / "dict" / "particles.h5"))
    # An earlier run's folder is refused without force, as the CLI does.
    with pytest.raises(matpoint.InputError, match="pass --force"):
        matpoint.run(path, out=str(tmp_path / "py"))
    matpoint.run(path, out=str(tmp_path / "py"), force=True)
    with pytest.raises(matpoint.InputError, match="/dx: expected a positive number"):
        matpoint.run(path, out=str(tmp_path / "bad"), set={"/dx": 0})
    assert not (tmp_path / "bad" / "particles.h5").exists()


def test_run_raises_simulation_error_and_keeps_the_frames_before(tmp_path):
    blowup = copy.deepcopy(JELLY)
    blowup["solver"] = {"dt": 2e-3}
    blowup["end_time"] = 1.0
    blowup["bodies"][0]["material"] = {"model": "neo_hookean", "density": 1000, "youngs_modulus": 1e7, "poisson_ratio": 0.3}
    with pytest.raises(matpoint.SimulationError, match="particle"):
        matpoint.run(blowup, out=str(tmp_path / "blowup"))
    assert len(matpoint.open_cache(str(tmp_path / "blowup"))) >= 1


def test_open_cache_reads_frames_as_numpy(tmp_path):
    path = write_scene(tmp_path, JELLY)
    cli("run", path, "--out", str(tmp_path / "run"), "--quiet")
    cache = matpoint.open_cache(str(tmp_path / "run"))
    assert len(cache) == 6 and cache.dim == 2 and cache.dx == 0.025 and cache.bodies == ["jelly"]
    assert cache.materials == ["jelly"] and cache.frame_rate == 50
    with h5py.File(str(tmp_path / "run" / "particles.h5"), "r") as f:
        for k in (0, 3, 5):
            frame = cache.frame(k)
            g = f["frames/%06d" % k]
            assert frame["time"] == g.attrs["time"]
            for name in ("position", "velocity", "mass", "J", "material", "body", "id"):
                assert frame[name].tobytes() == g[name][()].tobytes() and frame[name].dtype == g[name].dtype
    assert cache.frame(-1)["time"] == pytest.approx(0.1)
    with pytest.raises(IndexError):
        cache.frame(6)
    with pytest.raises(matpoint.IoError):
        matpoint.open_cache(str(tmp_path / "nothing_here"))
