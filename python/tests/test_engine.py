"""Engine / Context: round trips against `vilrt run`, bad input, threads, lifetime, zero copy, leaks."""
import gc
import threading
import time
import warnings

import numpy as np
import pytest

import vilrt
from conftest import run_cli, seeded


def cli_outputs(plan, inputs, work, tag):
    """Runs `vilrt run PLAN --load-inputs ... --dump-outputs DIR` (the C++ plan executor) on `inputs`."""
    d = work / f"cli_{tag}"
    d.mkdir(exist_ok=True)
    specs = []
    for name, a in inputs.items():
        f = d / f"{name}.in.f32"
        a.astype("<f4").tofile(f)
        specs.append(f"{name}:{f}")
    run_cli("run", plan, "--load-inputs", ",".join(specs), "--dump-outputs", d / "out")
    return {p.stem: np.fromfile(p, dtype="<f4") for p in (d / "out").glob("*.f32")}


def test_version():
    assert vilrt.__version__.count(".") == 2
    assert isinstance(vilrt.plan_format_version, int) and vilrt.plan_format_version >= 1


def test_tiny_bit_identical_to_cli(tiny_plan, work):
    e = vilrt.Engine(tiny_plan, backend="cpu")
    inputs = {"a": seeded((1, 4, 8, 8), 1), "b": seeded((1, 4, 8, 8), 2)}
    out = e.create_context().run(inputs)
    ref = cli_outputs(tiny_plan, inputs, work, "tiny")
    assert set(out) == set(ref) == {"y"}
    assert out["y"].dtype == np.float32 and out["y"].shape == (1, 4, 8, 8)
    np.testing.assert_array_equal(out["y"].ravel(), ref["y"])
    # and the formula itself, in numpy
    a, b = inputs["a"], inputs["b"]
    np.testing.assert_array_equal(out["y"], np.maximum(a + b, 0) * a - b)


def test_litevilnet_shapes_and_repeatability(lv_engine):
    e = lv_engine
    assert [i.name for i in e.inputs] == ["rgb", "geo"] and e.inputs[0].shape == (1, 3, 96, 320)
    assert [o.name for o in e.outputs] == ["logits"] and e.outputs[0].shape == (1, 1, 96, 320)
    inputs = {"rgb": seeded((1, 3, 96, 320), 3), "geo": seeded((1, 3, 96, 320), 4)}
    out = e.create_context().run(inputs)["logits"]
    assert out.dtype == np.float32 and np.isfinite(out).all() and out.std() > 0
    np.testing.assert_array_equal(out, e.create_context().run(inputs)["logits"])


def test_last_run_ms_is_the_cpp_share_of_the_call(lv_engine):
    ctx = lv_engine.create_context()
    assert ctx.last_run_ms == 0.0
    inputs = {"rgb": seeded((1, 3, 96, 320), 3), "geo": seeded((1, 3, 96, 320), 4)}
    for _ in range(3):
        t0 = time.perf_counter()
        ctx.run(inputs)
        wall_ms = (time.perf_counter() - t0) * 1e3
        # the C++ run() of a 96x320 LiteViLNet takes milliseconds, and is part of the call's wall time
        assert 0.1 < ctx.last_run_ms <= wall_ms


def test_describe_and_fallback(lv_engine):
    e = lv_engine
    assert "backend cpu" in e.describe() and "LiteViLNet" in e.describe()
    r = e.fallback_report()
    assert r["backend"] == "cpu" and r["on_cpu"] == [] and r["kernels"] > 100


@pytest.fixture(scope="module")
def tiny_ctx(tiny_plan):
    return vilrt.Engine(tiny_plan).create_context()


def test_wrong_shape(tiny_ctx):
    with pytest.raises(vilrt.InvalidArgumentError, match=r"input 'a'.*1x4x8x7.*1x4x8x8"):
        tiny_ctx.run({"a": np.zeros((1, 4, 8, 7), np.float32), "b": np.zeros((1, 4, 8, 8), np.float32)})


@pytest.mark.parametrize("dtype", [np.complex64, np.bool_, object])
def test_wrong_dtype(tiny_ctx, dtype):
    with pytest.raises(vilrt.InvalidArgumentError, match=r"input 'b'"):
        tiny_ctx.run({"a": np.zeros((1, 4, 8, 8), np.float32), "b": np.zeros((1, 4, 8, 8), dtype)})


def test_missing_and_unknown_key(tiny_ctx):
    with pytest.raises(vilrt.InvalidArgumentError, match=r"input 'b' \(1x4x8x8\) not given"):
        tiny_ctx.run({"a": np.zeros((1, 4, 8, 8), np.float32)})
    with pytest.raises(vilrt.InvalidArgumentError, match=r"'c' is not an input"):
        tiny_ctx.run({"a": np.zeros((1, 4, 8, 8), np.float32), "b": np.zeros((1, 4, 8, 8), np.float32),
                      "c": np.zeros(1, np.float32)})
    with pytest.raises(ValueError):  # InvalidArgumentError is also a ValueError
        tiny_ctx.run({"a": np.zeros((2, 2), np.float32)})


def test_corrupt_plan(tiny_plan, work):
    with pytest.raises(vilrt.IoError, match="missing.plan"):
        vilrt.Engine(work / "missing.plan")
    data = tiny_plan.read_bytes()
    bad = work / "truncated.plan"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises((vilrt.IoError, vilrt.InvalidModelError), match="truncated.plan"):
        vilrt.Engine(bad)
    notplan = work / "notplan.plan"
    notplan.write_bytes(b"\0" * 64)
    with pytest.raises(vilrt.InvalidModelError, match="not a vilrt plan"):
        vilrt.Engine(notplan)
    with pytest.raises(vilrt.Error):  # the base class catches them all
        vilrt.Engine(notplan)


def test_bad_options(tiny_plan, work):
    with pytest.raises(vilrt.InvalidArgumentError, match="backend 'gpu'"):
        vilrt.Engine(tiny_plan, backend="gpu")
    with pytest.raises(vilrt.InvalidArgumentError, match="fallback"):
        vilrt.Engine(tiny_plan, fallback="never")
    with pytest.raises(vilrt.InvalidArgumentError, match="precision"):
        vilrt.compile(work / "tiny.onnx", work / "x.plan", precision="int8")
    with pytest.raises(vilrt.InvalidArgumentError, match="compiled plan"):
        vilrt.compile(tiny_plan, work / "x.plan")


def test_conversion_warns_once_per_call(tiny_ctx):
    a, b = seeded((1, 4, 8, 8), 5), seeded((1, 4, 8, 8), 6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # contiguous float32: no warning at all
        ref = tiny_ctx.run({"a": a, "b": b})["y"]
    with pytest.warns(vilrt.ConversionWarning, match=r"input 'a' \(float64"):
        out = tiny_ctx.run({"a": a.astype(np.float64), "b": b})["y"]
    np.testing.assert_array_equal(out, ref)
    fortran = np.asfortranarray(b)
    with pytest.warns(vilrt.ConversionWarning, match=r"input 'b' \(non-contiguous"):
        out = tiny_ctx.run({"a": a, "b": fortran})["y"]
    np.testing.assert_array_equal(out, ref)


def test_zero_copy_binding(tiny_plan):
    """An input bound with set_input is read in place: changing the array after binding changes the
    next run's result without binding again."""
    ctx = vilrt.Engine(tiny_plan).create_context()
    a, b = seeded((1, 4, 8, 8), 7), seeded((1, 4, 8, 8), 8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ctx.set_input("a", a)
        ctx.set_input("b", b)
        first = ctx.run()["y"]
        a[...] = seeded((1, 4, 8, 8), 9)  # in place, same buffer
        second = ctx.run()["y"]
    np.testing.assert_array_equal(first, np.maximum(seeded((1, 4, 8, 8), 7) + b, 0) * seeded((1, 4, 8, 8), 7) - b)
    np.testing.assert_array_equal(second, np.maximum(a + b, 0) * a - b)
    assert not np.array_equal(first, second)


def test_context_outlives_engine(tiny_plan):
    ctx = vilrt.Engine(tiny_plan).create_context()  # the Python Engine is gone at once
    gc.collect()
    a, b = seeded((1, 4, 8, 8), 10), seeded((1, 4, 8, 8), 11)
    np.testing.assert_array_equal(ctx.run({"a": a, "b": b})["y"], np.maximum(a + b, 0) * a - b)
    assert ctx.engine.inputs[0].name == "a"


def test_parallel_contexts_identical(lv_engine):
    e = lv_engine
    inputs = {"rgb": seeded((1, 3, 96, 320), 12), "geo": seeded((1, 3, 96, 320), 13)}
    ref = e.create_context().run(inputs)["logits"]
    results, errors = [None] * 4, []

    def worker(i):
        try:
            ctx = e.create_context()
            results[i] = [ctx.run(inputs)["logits"] for _ in range(2)]
        except Exception as ex:  # reported below
            errors.append(ex)

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for r in results:
        for out in r:
            np.testing.assert_array_equal(out, ref)


def test_run_releases_the_gil(lv_engine):
    """While one thread is inside run(), another Python thread keeps executing."""
    ctx = lv_engine.create_context()
    inputs = {"rgb": seeded((1, 3, 96, 320), 14), "geo": seeded((1, 3, 96, 320), 15)}
    ctx.run(inputs)
    ticks = [0]
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks[0] += 1
            time.sleep(0.0002)  # gives the GIL away every tick

    t = threading.Thread(target=ticker)
    t.start()
    deltas = []
    for _ in range(3):
        before = ticks[0]
        ctx.run(inputs)
        deltas.append(ticks[0] - before)
    done.set()
    t.join()
    # Held GIL: the ticker could not tick during run() (delta 0 or 1); released: it ticks throughout.
    assert max(deltas) >= 5, deltas


def _rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_no_leak_over_10000_runs(tiny_plan):
    ctx = vilrt.Engine(tiny_plan, threads=1).create_context()
    a, b = seeded((1, 4, 8, 8), 16), seeded((1, 4, 8, 8), 17)
    for _ in range(1000):  # warm up allocator pools
        ctx.run({"a": a, "b": b})
    gc.collect()
    before = _rss_bytes()
    for _ in range(10000):
        out = ctx.run({"a": a, "b": b})
    gc.collect()
    growth = _rss_bytes() - before
    # Bound: 1 MiB over 10,000 runs (a leak of one 1 KiB output per run would be 10 MiB).
    assert growth < 1 << 20, f"RSS grew {growth} bytes over 10,000 runs"
    assert out["y"].shape == (1, 4, 8, 8)


def test_vulkan_backend(tiny_plan, work):
    """The tiny plan compiled for Vulkan runs on the Vulkan backend (lavapipe here) under the strict
    fallback policy and matches numpy within 2 ulp-scale (the device may contract a*b-c into an FMA)."""
    plan = vilrt.compile(work / "tiny.onnx", work / "tiny_vk.plan", backend="vulkan")
    e = vilrt.Engine(plan, backend="vulkan", fallback="strict")
    assert e.backend == "vulkan" and e.fallback_report()["on_cpu"] == []
    a, b = seeded((1, 4, 8, 8), 18), seeded((1, 4, 8, 8), 19)
    out = e.create_context().run({"a": a, "b": b})["y"]
    np.testing.assert_allclose(out, np.maximum(a + b, 0) * a - b, rtol=0, atol=1e-6)
