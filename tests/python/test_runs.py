"""Runs from Python: the GIL released, Ctrl-C, snapshots, sweeps."""

import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import frostdem
from conftest import TINY_SCENE


def long_scene(minutes=20000.0):
    """The tiny scene run for long enough to be interrupted (≈ 0.1 s per 2 h simulated)."""
    s = frostdem.Scene.from_file(TINY_SCENE)
    s["time.duration_min"] = minutes
    s["output.interval_min"] = 60.0
    return s


def interrupt_while_running(setup, call):
    """Runs a child Python that builds its scenes with `setup`, prints "running", calls `call`
    and exits 3 on KeyboardInterrupt; sends it SIGINT 1.5 s after "running". Returns its exit
    code, stdout, stderr and the seconds from the signal to its end."""
    script = textwrap.dedent(
        """
        import signal, sys, time, frostdem
        # Ctrl-C as in an interactive interpreter, even if the launcher ignores SIGINT (a
        # background job of a non-interactive shell does, and Python then keeps it ignored)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        {setup}
        print("running", flush=True)
        t = time.time()
        try:
            {call}
        except KeyboardInterrupt:
            print("interrupted after", time.time() - t, flush=True)
            sys.exit(3)
        """
    ).format(setup=setup, call=call)
    p = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout.readline().strip() == "running"
    time.sleep(1.5)
    sent = time.time()
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    return p.returncode, stdout, stderr, time.time() - sent


def test_ctrl_c_raises_keyboard_interrupt_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    code, stdout, stderr, after = interrupt_while_running(
        f"s = frostdem.Scene.from_file({str(TINY_SCENE)!r}); "
        's["time.duration_min"] = 1e6; s["output.interval_min"] = 60.0',
        f"frostdem.freeze(s, out={str(out)!r}, progress=False)",
    )
    assert code == 3, stderr
    assert "interrupted after" in stdout
    assert after < 5.0  # the run stops within a step, not at its end
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no staging directory either


def test_the_gil_is_released_during_a_run():
    # a pure-Python loop on this thread makes progress while another thread runs
    def spin(seconds):
        n, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            n += 1
        return n

    alone = spin(0.3) / 0.3

    def measure(minutes):
        # counts this thread's loop turns while another thread runs `minutes` of the scene
        done = threading.Event()
        result = {}

        def work():
            result["run"] = frostdem.freeze(long_scene(minutes), progress=False)
            done.set()

        t0 = time.perf_counter()
        th = threading.Thread(target=work)
        th.start()
        n = 0
        while not done.is_set():
            n += 1
        elapsed = time.perf_counter() - t0
        th.join()
        return n, elapsed, result["run"]

    # long enough to measure whatever the machine's speed: double the run until it takes 0.5 s
    minutes = 4000.0
    n, elapsed, run = measure(minutes)
    while elapsed <= 0.5 and minutes < 64000.0:
        minutes *= 2.0
        n, elapsed, run = measure(minutes)
    assert elapsed > 0.5, "the run is long enough to measure"
    # with the GIL held for the whole run this thread would be stopped for most of it
    assert n / elapsed > 0.2 * alone / 4, (n / elapsed, alone)
    assert run.summary["duration_s"] == minutes * 60.0


def test_threads_give_the_same_numbers_as_one_after_the_other():
    scenes = []
    for c in (-5.0, -7.0, -10.0):
        s = frostdem.Scene.from_file(TINY_SCENE)
        s["plates.top.temperature_c"] = c
        scenes.append(s)
    parallel = frostdem.sweep(scenes, workers=3)
    serial = [frostdem.freeze(s, progress=False) for s in scenes]
    for a, b in zip(parallel, serial):
        for k in ("max_water_content_pct", "front_height_end_m", "energy_residual_rel"):
            assert a.summary[k] == b.summary[k]
    fronts = [r.summary["front_height_end_m"] for r in parallel]
    # freezing from the top plate down: the colder the plate, the lower the front
    assert fronts[0] > fronts[1] > fronts[2]


def test_sweep_writes_one_dir_per_run(tmp_path):
    scenes = [frostdem.Scene.from_file(TINY_SCENE) for _ in range(2)]
    outs = [tmp_path / "a", tmp_path / "b"]
    runs = frostdem.sweep(scenes, outs=outs, workers=2)
    assert [r.out for r in runs] == [str(o) for o in outs]
    assert all((o / "summary.json").is_file() for o in outs)
    with pytest.raises(ValueError, match="outs"):
        frostdem.sweep(scenes, outs=outs[:1])


def test_snapshot_arrays_have_the_fields_and_units():
    s = frostdem.Scene.from_file(TINY_SCENE)
    s["output.snapshot_min"] = [0.0, 60.0]
    run = frostdem.freeze(s, progress=False)
    assert run.snapshot_times_min == [0.0, 60.0, 120.0]
    first = run.snapshot(0.0)
    n = len(first["particle"])
    assert n == 125  # the sample elements of the tiny packing between the plates
    assert first["position_m"].shape == (n, 3)
    for k in ("radius_m", "temperature_c", "theta_l", "theta_i", "water_content_pct"):
        assert first[k].shape == (n,), k
    # the initial state in the edge units: +10 °C, W = 20 % (the scene's initial values)
    np.testing.assert_allclose(first["temperature_c"], 10.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(first["water_content_pct"], 20.0, rtol=1e-9)
    assert (first["theta_i"] == 0.0).all()
    # positions in metres, between the plates (z 5 … 25 mm); radii about 1.5 mm
    z = first["position_m"][:, 2]
    assert z.min() >= 0.005 and z.max() <= 0.025
    assert 0.001 < first["radius_m"].min() and first["radius_m"].max() < 0.002
    end = run.snapshot(120.0)
    assert end["time_min"] == 120.0
    assert end["theta_i"].max() > 0.0  # ice near the cold plate
    cold = end["position_m"][:, 2] > 0.02
    assert end["temperature_c"][cold].mean() < end["temperature_c"][~cold].mean()
    with pytest.raises(KeyError, match=r"\[0.0, 60.0, 120.0\]"):
        run.snapshot(30.0)


def test_front_and_profiles_in_edge_units():
    run = frostdem.freeze(frostdem.Scene.from_file(TINY_SCENE), progress=False)
    f = run.front
    bottom = run.summary["sample_bottom_z_m"]
    ok = ~np.isnan(f["front_height_m"].to_numpy())
    np.testing.assert_array_equal(
        f["front_z_m"].to_numpy()[ok], f["front_height_m"].to_numpy()[ok] + bottom
    )
    w = run.water_profile
    assert set(w["slice_m"]) == {0.004, 0.002}  # output.slice_m and fine_slice_m
    # the water drawn to the front: above the initial 20 % somewhere, the coarse maximum the summary's
    coarse = w[w["slice_m"] == 0.004]
    assert coarse["water_content_pct"].max() == run.summary["max_water_content_pct"] > 20.0
    t = run.temperature_profile
    assert list(t.columns) == ["height_m", "temperature_c", "z_m"]
    assert -7.0 < t["temperature_c"].min() and t["temperature_c"].max() < 1.0
    d = run.diagnostics
    assert d["steps"].iloc[-1] == run.summary["stats"]["steps"] == 120


def test_ctrl_c_during_a_sweep_stops_every_run(tmp_path):
    outs = [tmp_path / "a", tmp_path / "b", tmp_path / "c"]
    code, stdout, stderr, after = interrupt_while_running(
        f"scenes = [frostdem.Scene.from_file({str(TINY_SCENE)!r}) for _ in range(3)]\n"
        "for s in scenes:\n"
        '    s["time.duration_min"] = 1e6; s["output.interval_min"] = 60.0',
        f"frostdem.sweep(scenes, workers=2, outs={[str(o) for o in outs]!r})",
    )
    assert code == 3, stderr
    assert after < 5.0  # the two runs under way stop, the third never starts
    assert list(tmp_path.iterdir()) == []


def test_cancel_runs_stops_a_run_on_another_thread():
    caught = []

    def work():
        try:
            frostdem.freeze(long_scene(1e6), progress=False)
        except KeyboardInterrupt as e:
            caught.append(str(e))

    th = threading.Thread(target=work)
    th.start()
    time.sleep(0.5)
    assert th.is_alive()
    frostdem.cancel_runs()
    th.join(timeout=10)
    assert not th.is_alive() and caught and "cancel" in caught[0]
    # a run started afterwards is not affected
    assert frostdem.freeze(frostdem.Scene.from_file(TINY_SCENE), progress=False).summary


def test_progress_true_shows_a_tqdm_bar_to_the_end(tmp_path):
    pytest.importorskip("tqdm")
    code = (
        "import frostdem\n"
        f"frostdem.freeze(frostdem.Scene.from_file({str(TINY_SCENE)!r}))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert "freeze" in out.stderr and "120/120" in out.stderr, out.stderr
    quiet = subprocess.run(
        [sys.executable, "-c", code.replace("))", "), progress=False)")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
