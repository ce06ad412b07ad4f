"""Fixtures of the vilrt Python suite: the CLI, the shared data, and small plans compiled once.

Environment (set by ctest, python/tests/CMakeLists.txt): VILRT_CLI (build/bin/vilrt), VILRT_DATA_DIR,
VILRT_TEST_WORK (scratch folder), VILRT_SOURCE_DIR.
"""
import os
import pathlib
import subprocess

import numpy as np
import pytest

import vilrt

SOURCE_DIR = pathlib.Path(os.environ.get("VILRT_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
CLI = pathlib.Path(os.environ.get("VILRT_CLI", SOURCE_DIR / "build" / "bin" / "vilrt"))
DATA_DIR = pathlib.Path(os.environ.get("VILRT_DATA_DIR", SOURCE_DIR.parent / "shared" / "data"))
WORK = pathlib.Path(os.environ.get("VILRT_TEST_WORK", SOURCE_DIR / "build" / "testdata" / "python"))


def run_cli(*args):
    r = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"vilrt {' '.join(map(str, args))} failed:\n{r.stdout}\n{r.stderr}"
    return r.stdout


@pytest.fixture(scope="session")
def work():
    WORK.mkdir(parents=True, exist_ok=True)
    return WORK


@pytest.fixture(scope="session")
def data_dir():
    assert DATA_DIR.is_dir(), f"shared data missing: {DATA_DIR}"
    return DATA_DIR


@pytest.fixture(scope="session")
def lv_plan(work):
    """The built-in LiteViLNet at 96 x 320 (seeded weights, no aux heads), FP32 CPU plan."""
    graph = work / "lv96x320.vgraph"
    run_cli("export-litevilnet", "--height", 96, "--width", 320, "--no-aux", "-o", graph)
    return pathlib.Path(vilrt.compile(graph, work / "lv96x320.plan"))


@pytest.fixture(scope="session")
def lv_engine(lv_plan):
    """One CPU engine (1 thread per context) of lv_plan, shared by the tests that only run it."""
    return vilrt.Engine(lv_plan, backend="cpu", threads=1)


def _tiny_onnx(path):
    """y = relu(a + b) * a - b on 1 x 4 x 8 x 8 inputs: elementwise ops only, so every backend and the
    reference compute the same floats (no reassociation)."""
    import onnx
    from onnx import TensorProto, helper
    shape = [1, 4, 8, 8]
    nodes = [
        helper.make_node("Add", ["a", "b"], ["s"], name="add"),
        helper.make_node("Relu", ["s"], ["r"], name="relu"),
        helper.make_node("Mul", ["r", "a"], ["m"], name="mul"),
        helper.make_node("Sub", ["m", "b"], ["y"], name="sub"),
    ]
    g = helper.make_graph(nodes, "tiny",
                          [helper.make_tensor_value_info(n, TensorProto.FLOAT, shape) for n in ("a", "b")],
                          [helper.make_tensor_value_info("y", TensorProto.FLOAT, shape)])
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 13)])
    onnx.save(m, str(path))


@pytest.fixture(scope="session")
def tiny_plan(work):
    model = work / "tiny.onnx"
    _tiny_onnx(model)
    return pathlib.Path(vilrt.compile(model, work / "tiny.plan"))


def seeded(shape, seed):
    return np.random.default_rng(seed).uniform(-1, 1, size=shape).astype(np.float32)
