"""The batch runner (stariss_jax/analysis/batch.py): chunking and padding, the zarr store opened by xarray,
resume after a real signal to a real process, and sharding over two host devices."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stariss_jax.analysis.batch import grid_inputs, open_results, run_batch, write_summary

ROOT = Path(__file__).resolve().parent.parent


def _toy(x):
    import jax.numpy as jnp

    a, b = x["a"], x["b"]
    return {"f": a**2 + 3.0 * b, "v": jnp.stack([a, b, a * b])}


def test_grid_store_values_labels_and_padding(tmp_path):
    """Every configuration's output equals fn evaluated by hand (closed form, exact in binary: small integers and
    halves), the padded last chunk included (10 configurations, chunks of 4); xarray labels the grid axes."""
    ins, axes = grid_inputs({"a": [0.5, 1.0, 2.0, 3.0, 4.0], "b": [-1.0, 2.0]})
    rep = run_batch(_toy, ins, tmp_path / "s.zarr", chunk_size=4, grid_axes=axes, progress=False)
    assert rep.n_chunks == 3 and rep.computed == [0, 1, 2]
    ds = open_results(tmp_path / "s.zarr")
    assert ds["f"].dims == ("a", "b") and ds["v"].dims == ("a", "b", "v_dim0")
    A, B = np.meshgrid(axes["a"], axes["b"], indexing="ij")
    np.testing.assert_array_equal(ds["f"].values, A**2 + 3.0 * B)
    np.testing.assert_array_equal(ds["v"].sel(a=2.0, b=-1.0).values, [2.0, -1.0, -2.0])
    flat = open_results(tmp_path / "s.zarr", unstack=False)
    np.testing.assert_array_equal(flat["a"].values, ins["a"])
    csv_path, json_path = write_summary(tmp_path / "s.zarr")
    assert csv_path.read_text().splitlines()[0].split(",")[:2] == ["a", "b"]
    assert len(csv_path.read_text().splitlines()) == 11
    # resuming with other values is refused, naming the input
    ins2 = dict(ins, b=ins["b"] + 1.0)
    with pytest.raises(ValueError, match="input 'b'"):
        run_batch(_toy, ins2, tmp_path / "s.zarr", chunk_size=4, grid_axes=axes, progress=False)
    with pytest.raises(ValueError, match=r"attrs \['x'\] differ"):
        run_batch(_toy, ins, tmp_path / "s.zarr", chunk_size=4, grid_axes=axes, progress=False, attrs={"x": 1})
    with pytest.raises(ValueError, match="input 'a'"):
        run_batch(_toy, {"a": np.array([1.0, np.nan])}, tmp_path / "t.zarr", progress=False)


# ---------------------------------------------------------------------------------- real processes, real signals
GRID = ["--grid", "acs.k_rate=1,1.5,2,2.5,3,3.5", "--grid", "acs.k_attitude=1,2"]
COMMON = ["phase1-rigid", "--t-end", "2", "--dt", "0.02", "--set", "config.save_every=10",
          "--set", "config.orbit_model=circular", "--outputs", "max_pointing_error_deg,max_root_moment_Nm",
          "--chunk", "2", "--no-progress"] + GRID  # 12 configurations, 6 chunks


def _env(devices=1):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("STARISS_JAX_CACHE", str(ROOT / ".jax-cache"))  # the suite's cache: compile once
    if devices > 1:
        env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={devices}").strip()
    return env


def _cli(out, *extra, devices=1):
    return [sys.executable, "-m", "stariss_jax", "batch", *COMMON, "--out", str(out), *extra]


def _interrupt_after(out, n_done, sig, timeout=600):
    """Start the batch, wait until ``n_done`` chunks are on disk, send ``sig``; return the finished process."""
    proc = subprocess.Popen(_cli(out, "--throttle", "2"), env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    done_dir = out / "results.zarr" / "chunk_done" / "c"
    t0 = time.time()
    while time.time() - t0 < timeout:
        if done_dir.is_dir() and len(list(done_dir.iterdir())) >= n_done:
            break
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    assert proc.poll() is None, f"the batch ended before it could be interrupted: {proc.communicate()}"
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    return proc.returncode, stdout, stderr


def _runs(out):
    import zarr

    g = zarr.open_group(str(out / "results.zarr"), mode="r")
    return np.asarray(g["chunk_done"][...]), np.asarray(g["chunk_run"][...])


def test_one_axis_grid_is_labelled_by_its_values(tmp_path):
    """A grid of one axis (``--grid PATH=...`` once) opens with that axis as its dimension (it used to fail:
    ``unstack`` needs a multi-index); values by hand, exact."""
    ins, axes = grid_inputs({"a": [3.0, 0.5, 2.0]})
    run_batch(lambda x: {"f": x["a"] ** 2}, ins, tmp_path / "s.zarr", chunk_size=2, grid_axes=axes, progress=False)
    ds = open_results(tmp_path / "s.zarr")
    assert ds["f"].dims == ("a",)
    np.testing.assert_array_equal(ds["a"].values, [3.0, 0.5, 2.0])
    np.testing.assert_array_equal(ds["f"].values, [9.0, 0.25, 4.0])


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The reference `stariss-jax batch` run, uninterrupted, on one process (both tests below compare to it; the
    same command line, so it is run once per module)."""
    ref = tmp_path_factory.mktemp("uninterrupted") / "run"
    res = subprocess.run(_cli(ref), env=_env(), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    return ref


def test_batch_resumes_after_sigint_and_sigterm_and_equals_an_uninterrupted_run(tmp_path, uninterrupted):
    """A real `stariss-jax batch` process is interrupted by SIGINT once its first chunk is on disk, resumed and
    interrupted again by SIGTERM, then resumed to the end. The chunks finished before an interruption are not
    recomputed (``chunk_run`` keeps the run that made them) and the final Dataset equals that of an
    uninterrupted run exactly: both runs execute the same compiled program (same static configuration and
    shapes, loaded from the same persistent cache) on the same inputs, and XLA's CPU code is deterministic."""
    out = tmp_path / "interrupted"
    rc, _, err = _interrupt_after(out, 1, signal.SIGINT)
    assert rc == 130 and "interrupted with" in err, err
    done1, run1 = _runs(out)
    assert 1 <= done1.sum() < done1.size and set(run1[done1]) == {1}
    rc, _, err = _interrupt_after(out, int(done1.sum()) + 1, signal.SIGTERM)
    assert rc == 130 and "interrupted with" in err, err
    done2, run2 = _runs(out)
    assert done2.sum() > done1.sum() and done2.sum() < done2.size
    np.testing.assert_array_equal(run2[done1], run1[done1])  # chunks of run 1 were not redone by run 2
    res = subprocess.run(_cli(out), env=_env(), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert f"{int(done2.sum())} already done (resumed)" in res.stdout
    done3, run3 = _runs(out)
    assert done3.all()
    np.testing.assert_array_equal(run3[done2], run2[done2])
    assert set(run3[~done2]) == {3}

    a, b = open_results(out / "results.zarr"), open_results(uninterrupted / "results.zarr")
    for k in ("max_pointing_error_deg", "max_root_moment_Nm", "ok"):
        np.testing.assert_array_equal(a[k].values, b[k].values)
    assert a["max_root_moment_Nm"].dims == ("acs.k_rate", "acs.k_attitude")
    assert (out / "summary.csv").exists() and (out / "summary.json").exists()

    # two host devices: every chunk sharded over both; the same results as the 1-device run to round-off
    shard = tmp_path / "two-devices"
    res = subprocess.run(_cli(shard), env=_env(devices=2), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "2 device(s)" in res.stdout
    c = open_results(shard / "results.zarr")
    # The sharded program is compiled separately (a per-device batch of 1 instead of 2), so the runs differ by
    # round-off. Pointing error: 100 RK4 steps of a stable closed loop accumulate ~n eps ~ 1e-14 relative; 1e-11
    # leaves a wide margin. Peak root moment (~35 N m): the remainder of the arrays' inertial loads (drive-axis
    # inertia ~3e5 kg m^2 times angular accelerations, plus the exact torque limiter's switch), where the
    # round-off of the terms is ~1e4 times that of the result; measured 1.6e-10 relative, bound 1e-8.
    np.testing.assert_allclose(c["max_pointing_error_deg"].values, b["max_pointing_error_deg"].values, rtol=1e-11)
    np.testing.assert_allclose(c["max_root_moment_Nm"].values, b["max_root_moment_Nm"].values, rtol=1e-8)
    np.testing.assert_array_equal(c["ok"].values, b["ok"].values)


def test_batch_command_errors_name_the_field(capsys):
    from stariss_jax.cli import main

    assert main(["batch", "phase1-rigid", "--grid", "acs.no_such_gain=1,2"]) == 2
    assert "acs.no_such_gain" in capsys.readouterr().err
    assert main(["batch", "phase1-rigid", "--grid", "acs.k_rate=a,b"]) == 2
    assert "--grid 'acs.k_rate=a,b'" in capsys.readouterr().err


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_under_jax_distributed_on_loopback_equal_the_single_process_run(tmp_path, uninterrupted):
    """Two real `stariss-jax batch` processes under jax.distributed (coordinator on 127.0.0.1, CPU) write one
    store: process 0 takes chunks 0, 2, 4 and process 1 chunks 1, 3, 5 (round robin), every chunk is computed
    once (chunk_run = 1 everywhere, all chunks done), and the combined Dataset equals a single-process run
    exactly: each process runs the same compiled program (one local device each, same shapes, the suite's
    persistent cache) on the same inputs, and XLA's CPU code is deterministic."""
    port = _free_port()
    out = tmp_path / "two-processes"
    procs = [subprocess.Popen(_cli(out, "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2",
                                   "--process-id", str(i)), env=_env(), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for i in range(2)]
    res = [p.communicate(timeout=600) for p in procs]
    for p, (so, se) in zip(procs, res):
        assert p.returncode == 0, se[-3000:]
    assert "process 0 of 2: computed chunks [0, 2, 4]" in res[0][0], res[0][0]
    assert "process 1 of 2: computed chunks [1, 3, 5]" in res[1][0], res[1][0]
    done, run = _runs(out)
    assert done.all() and set(run) == {1}
    a, b = open_results(out / "results.zarr"), open_results(uninterrupted / "results.zarr")
    for k in ("max_pointing_error_deg", "max_root_moment_Nm", "ok"):
        np.testing.assert_array_equal(a[k].values, b[k].values)
    assert (out / "summary.csv").exists()  # written by process 0


def test_distributed_options_are_checked(capsys):
    from stariss_jax.cli import main

    assert main(["batch", "phase1-rigid", "--grid", "acs.k_rate=1,2", "--coordinator", "127.0.0.1:1"]) == 2
    assert "go together" in capsys.readouterr().err
    assert main(["batch", "phase1-rigid", "--grid", "acs.k_rate=1,2", "--coordinator", "127.0.0.1:1",
                 "--num-processes", "2", "--process-id", "2"]) == 2
    assert "--process-id 2" in capsys.readouterr().err
