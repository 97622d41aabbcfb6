"""The module's renders, partials and merges against the command line's files, bit for bit."""

import json
import signal
import threading
import time
import _thread

import numpy as np
import pytest

import embrace

SMALL = dict(width=24, height=16, spp=4)
FLAGS = ["--width", "24", "--height", "16", "--spp", "4", "-q"]


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


def test_image_equals_the_clis_exr(studio, cli, tmp_path):
    exr = tmp_path / "cli.exr"
    cli("render", studio, "-o", exr, *FLAGS, "--aov", "albedo,depth", "--sampler", "random", "--seed", "3")
    r = embrace.render(studio, aov=("albedo", "depth"), sampler="random", seed=3, **SMALL)
    assert r.image.dtype == np.float32 and r.image.shape == (16, 24, 3) and r.image.flags["C_CONTIGUOUS"]
    ch = embrace.read_exr(exr)
    np.testing.assert_array_equal(bits(np.stack([ch["R"], ch["G"], ch["B"]], axis=-1)), bits(r.image))
    np.testing.assert_array_equal(bits(ch["A"]), bits(r.alpha))
    albedo = np.stack([ch["albedo.R"], ch["albedo.G"], ch["albedo.B"]], axis=-1)
    np.testing.assert_array_equal(bits(albedo), bits(r.aov["albedo"]))
    np.testing.assert_array_equal(bits(ch[[k for k in ch if k.startswith("depth.")][0]]), bits(r.aov["depth"]))
    assert (r.spp_map == 4).all() and r.variance.shape == (16, 24, 3)
    assert r.stats["spp"] == 4 and r.stats["sampler"] == "random" and r.stats["seed"] == 3
    assert ch["attributes"]["embrace.sampler"] == "random"


def test_partials_merge_with_the_clis_to_the_one_process_image(studio, cli, tmp_path):
    whole = embrace.render(studio, **SMALL)
    mine = embrace.render(studio, samples=(0, 2), **SMALL)
    assert isinstance(mine, embrace.Partial) and mine.samples == [(0, 2)]
    theirs = tmp_path / "b.partial"
    cli("render", studio, "--samples", "2..4", "--partial", theirs, *FLAGS)
    merged = embrace.merge([mine, theirs])
    np.testing.assert_array_equal(bits(merged.image), bits(whole.image))
    assert merged.stats["spp"] == 4 and merged.partial.samples == [(0, 4)]
    # The command line merges the module's file too, to the same pixels.
    saved = tmp_path / "a.partial"
    mine.save(saved)
    cli("merge", saved, theirs, "-o", tmp_path / "m.exr", "-q")
    ch = embrace.read_exr(tmp_path / "m.exr")
    np.testing.assert_array_equal(bits(np.stack([ch["R"], ch["G"], ch["B"]], -1)), bits(whole.image))
    # A file read back is written back byte for byte.
    embrace.load_partial(saved).save(tmp_path / "again.partial")
    assert (tmp_path / "again.partial").read_bytes() == saved.read_bytes()


def test_scene_info_is_infos_json(studio, cli):
    scene = embrace.load(studio)
    assert scene.info() == json.loads(cli("info", studio, "--json").stdout)
    assert scene.triangles > 0 and scene.cameras >= 1 and len(scene.bounds) == 2
    np.testing.assert_array_equal(embrace.render(scene, **SMALL).image, embrace.render(studio, **SMALL).image)


def test_errors_are_the_clis(studio, cli, tmp_path):
    missing = tmp_path / "missing.glb"
    with pytest.raises(embrace.InputError) as e:
        embrace.render(missing, **SMALL)
    p = cli("render", missing, *FLAGS, check=False)
    assert p.returncode == 2 and p.stderr.strip() == f"embrace: {e.value}"
    bad_map = tmp_path / "bad.hdr"
    bad_map.write_bytes(b"not a map")
    with pytest.raises(embrace.InputError, match="bad.hdr"):
        embrace.render(studio, env=bad_map, **SMALL)
    with pytest.raises(embrace.InputError, match="bad.hdr"):
        embrace.sampling.env(bad_map, np.zeros((1, 2)))
    with pytest.raises(embrace.InputError) as e:
        embrace.render(studio, strategy="nope", **SMALL)
    p = cli("render", studio, "--strategy", "nope", *FLAGS, check=False)
    assert p.returncode == 2 and p.stderr.strip() == f"embrace: {e.value} (see embrace --help)"
    with pytest.raises(embrace.InputError, match="--no-such-flag"):
        embrace.render(studio, no_such_flag=1, **SMALL)
    with pytest.raises(embrace.InputError, match="--samples"):
        embrace.render(studio, samples=(0, 8), **SMALL)


def test_compare_rows(studio):
    rows = embrace.compare(
        studio, methods=["mis/sobol", "bsdf/random"], spp=[1, 4], seeds=1, width=16, height=12, reference_spp=16
    )
    assert [(r["method"], r["spp"]) for r in rows] == [("mis/sobol", 1), ("mis/sobol", 4), ("bsdf/random", 1), ("bsdf/random", 4)]
    for r in rows:
        assert r["budget_kind"] == "spp" and r["rel_mse"] > 0 and r["seconds"] > 0 and r["rays"] > 0


def test_the_gil_is_released_while_rendering(studio):
    ticks = [0]
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        time.sleep(0.01)
        before = ticks[0]
        r = embrace.render(studio, width=64, height=48, spp=64, threads=1)
        during = ticks[0] - before
    finally:
        done.set()
        t.join()
    # A render that held the GIL would leave the counter where it was.
    assert during >= 20, (during, r.stats["seconds_render"])


def test_ctrl_c_stops_the_render(studio):
    # Python's own SIGINT handler, whatever the process inherited: a process started with SIGINT
    # ignored (a background job of a non-interactive shell) has none, and interrupt_main then
    # does nothing. The render's time budget makes a render that ignores the interrupt fail the
    # test after 20 s instead of hanging it.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    t0 = time.perf_counter()
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            embrace.render(studio, width=64, height=48, time=20, threads=1)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.perf_counter() - t0 < 15
