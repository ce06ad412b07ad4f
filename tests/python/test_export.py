"""ONNX export (opset 13/17, BN folded/kept), I/O dumps and the weight dump."""

import contextlib
import functools
import io
import hashlib
import json
import math
import os
import tempfile
import unittest

import numpy as np
import onnx
import onnx.numpy_helper
import torch
import torch.nn as nn

from _common import L, TEST_H, TEST_W, seeded_model

import export_onnx as E  # noqa: E402  (path set up by _common)
import export_weights as W  # noqa: E402
import onnx_exec  # noqa: E402

VARIANTS = [(13, False), (13, True), (17, False), (17, True)]

# Op types each variant may emit (docs/model.md lists them with counts).
COMMON_OPS = {"Add", "Concat", "Constant", "Conv", "Div", "Erf", "Gemm", "GlobalAveragePool",
              "HardSigmoid", "MatMul", "Mul", "ReduceMean", "Relu", "Reshape", "Resize",
              "Sigmoid", "Slice", "Softmax", "Sub"}
OPS = {13: COMMON_OPS | {"Pow", "Sqrt"}, 17: COMMON_OPS | {"HardSwish", "LayerNormalization"}}


@functools.lru_cache(maxsize=None)
def exported(opset, keep_bn):
    return E.export(seeded_model(), None, TEST_H, TEST_W, opset, keep_bn)


def _bn_modules(model):
    return [(n, m) for n, m in model.named_modules() if isinstance(m, nn.BatchNorm2d)]


class TestOnnxExport(unittest.TestCase):
    def test_variants(self):
        model = seeded_model()
        counts = L.count_params(model)
        bns = _bn_modules(model)
        bn_ch = sum(m.num_features for _, m in bns)
        # BNs whose preceding conv already had a bias (Coordinate Attention's conv1)
        bn_after_bias_conv = sum(ms.ca.bn1.num_features for ms in model.msfm)
        for opset, keep_bn in VARIANTS:
            with self.subTest(opset=opset, keep_bn=keep_bn):
                p = exported(opset, keep_bn)
                onnx.checker.check_model(p)
                self.assertEqual(p.opset_import[0].version, opset)
                self.assertEqual([i.name for i in p.graph.input], ["rgb", "geo"])
                self.assertEqual([o.name for o in p.graph.output], ["logits"])
                dims = lambda v: [d.dim_value for d in v.type.tensor_type.shape.dim]  # noqa: E731
                for v in p.graph.input:
                    self.assertEqual(dims(v), [1, 3, TEST_H, TEST_W])
                    self.assertEqual(v.type.tensor_type.elem_type, onnx.TensorProto.FLOAT)
                self.assertEqual(dims(p.graph.output[0]), [1, 1, TEST_H, TEST_W])

                hist = E.op_histogram(p)
                expected_ops = OPS[opset] | ({"BatchNormalization"} if keep_bn else set())
                self.assertEqual(set(hist), expected_ops)
                self.assertEqual(hist["Conv"], 149)
                self.assertEqual(hist["Softmax"], 5)
                self.assertEqual(hist["Resize"], 5)
                self.assertEqual(hist.get("BatchNormalization", 0), len(bns) if keep_bn else 0)
                self.assertNotIn("Transpose", hist)
                self.assertNotIn("Dropout", hist)

                numel = E.initializer_numel(p)
                base = counts["total"] - counts["aux"]          # aux heads are not in the graph
                if keep_bn:
                    self.assertEqual(numel, base + 2 * bn_ch)   # + running_mean/var
                else:
                    # gamma/beta removed, a bias of C added unless the conv had one
                    self.assertEqual(numel, base - bn_ch - bn_after_bias_conv)

    def test_softmax_is_one_query_over_n(self):
        for opset in (13, 17):
            p = onnx.shape_inference.infer_shapes(exported(opset, False), strict_mode=True)
            shapes = {v.name: [d.dim_value for d in v.type.tensor_type.shape.dim]
                      for v in list(p.graph.value_info) + list(p.graph.output)}
            ns = []
            for n in p.graph.node:
                if n.op_type == "Softmax":
                    axis = [a.i for a in n.attribute if a.name == "axis"]
                    s = shapes[n.input[0]]
                    self.assertEqual(len(s), 3)
                    self.assertEqual(s[:2], [1, 1])
                    self.assertIn(axis[0], (-1, 2))
                    ns.append(s[2])
            self.assertEqual(ns, [(TEST_H // 2 ** (l + 1)) * (TEST_W // 2 ** (l + 1))
                                  for l in range(5)])
            n0 = ns[0]
            biggest = max(math.prod(s) for s in shapes.values() if s)
            self.assertLess(biggest, n0 * n0 // 100)     # nothing N x N anywhere

    def test_resize_is_bilinear_half_pixel_x2(self):
        p = exported(17, False)
        consts = {n.output[0]: onnx.numpy_helper.to_array(n.attribute[0].t)
                  for n in p.graph.node if n.op_type == "Constant"}
        for n in p.graph.node:
            if n.op_type == "Resize":
                attrs = {a.name: a.s.decode() if a.type == onnx.AttributeProto.STRING else a.i
                         for a in n.attribute}
                self.assertEqual(attrs["mode"], "linear")
                self.assertEqual(attrs["coordinate_transformation_mode"], "half_pixel")
                self.assertEqual(list(consts[n.input[2]]), [1.0, 1.0, 2.0, 2.0])

    def test_keep_bn_initializers_are_the_state_dict(self):
        model = seeded_model()
        sd = {k: v for k, v in model.state_dict().items()
              if not k.endswith("num_batches_tracked") and not k.startswith("aux.")}
        for opset in (13, 17):
            p = exported(opset, True)
            inits = {t.name: onnx.numpy_helper.to_array(t) for t in p.graph.initializer}
            self.assertEqual(set(inits), set(sd))
            for k, v in sd.items():
                np.testing.assert_array_equal(inits[k], v.numpy(), err_msg=k)
            for n in p.graph.node:
                if n.op_type == "BatchNormalization":
                    self.assertEqual(len(n.output), 1)

    def test_folded_keeps_names_of_unfused_params(self):
        sd = seeded_model().state_dict()
        p = exported(17, False)
        inits = {t.name: onnx.numpy_helper.to_array(t) for t in p.graph.initializer}
        keys = ["head.weight", "head.bias", "decoder.bottleneck.weight"]
        for l in range(5):
            keys += [f"msfm.{l}.reduce.weight", f"msfm.{l}.reduce.bias",
                     f"msfm.{l}.eca.conv.weight", f"msfm.{l}.ca.conv_h.weight",
                     f"msfm.{l}.cma.wq.weight", f"msfm.{l}.cma.wk.weight",
                     f"msfm.{l}.cma.wv.bias", f"msfm.{l}.cma.wo.weight",
                     f"msfm.{l}.cma.norm.weight"]
        for i in range(4):
            keys.append(f"decoder.up.{i}.skip.weight")
        for k in keys:
            self.assertIn(k, inits)
            np.testing.assert_array_equal(inits[k], sd[k].numpy(), err_msg=k)
        # the shared reduction conv is one initializer used by two Conv nodes
        uses = sum(1 for n in p.graph.node for i in n.input if i == "msfm.0.reduce.weight")
        self.assertEqual(uses, 2)


class TestOnnxSemantics(unittest.TestCase):
    """Run the exported graphs with an independent ONNX interpreter (onnx_exec.py)."""

    def test_exports_reproduce_pytorch(self):
        model = seeded_model()
        rgb, geo = E.make_inputs(TEST_H, TEST_W)
        with torch.no_grad():
            ref = model(rgb, geo).numpy()
        for opset, keep_bn in VARIANTS:
            with self.subTest(opset=opset, keep_bn=keep_bn):
                out = onnx_exec.run(exported(opset, keep_bn), {"rgb": rgb, "geo": geo})["logits"]
                self.assertEqual(out.shape, ref.shape)
                np.testing.assert_allclose(out, ref, rtol=0, atol=2e-5)

    def test_interpreter_resize_is_independent_of_torch(self):
        # the interpreter's Resize follows the ONNX half_pixel formula; torch agrees
        x = torch.randn(1, 3, 5, 7)
        ref = torch.nn.functional.interpolate(x, scale_factor=2.0, mode="bilinear",
                                              align_corners=False)
        torch.testing.assert_close(onnx_exec._bilinear_half_pixel(x, 2.0, 2.0), ref)


class TestCli(unittest.TestCase):
    def test_cli_io_and_checkpoint(self):
        with tempfile.TemporaryDirectory() as d:
            ck = os.path.join(d, "seed3.pth")
            io1, io2 = os.path.join(d, "io1"), os.path.join(d, "io2")
            onnx_path = os.path.join(d, "m.onnx")
            quiet = contextlib.redirect_stdout(io.StringIO())
            with quiet:
                rc = E.main(["--seed", "3", "--height", "64", "--width", "96", "--opset", "13",
                             "-o", onnx_path, "--save-checkpoint", ck, "--write-io", io1,
                             "--io-taps"])
            self.assertEqual(rc, 0)
            onnx.checker.check_model(onnx_path)
            with contextlib.redirect_stdout(io.StringIO()):
                rc = E.main(["--checkpoint", ck, "--height", "64", "--width", "96", "--no-onnx",
                             "--write-io", io2])
            self.assertEqual(rc, 0)
            with open(os.path.join(io1, "io.json")) as f:
                meta = json.load(f)
            self.assertEqual(meta["inputs"]["rgb"]["shape"], [1, 3, 64, 96])
            self.assertEqual(meta["outputs"]["logits"]["shape"], [1, 1, 64, 96])
            self.assertIn("msfm.0", meta["taps"])
            for name in ("rgb.f32", "geo.f32", "logits.f32"):
                a = np.fromfile(os.path.join(io1, name), dtype="<f4")
                b = np.fromfile(os.path.join(io2, name), dtype="<f4")
                np.testing.assert_array_equal(a, b, err_msg=name)
            self.assertEqual(os.path.getsize(os.path.join(io1, "logits.f32")), 64 * 96 * 4)
            # the files are what the model computes on the seeded inputs
            m = L.build_model(seed=3)
            rgb = torch.from_numpy(np.fromfile(os.path.join(io1, "rgb.f32"), "<f4")).reshape(1, 3, 64, 96)
            geo = torch.from_numpy(np.fromfile(os.path.join(io1, "geo.f32"), "<f4")).reshape(1, 3, 64, 96)
            with torch.no_grad():
                ref = m(rgb, geo).numpy().ravel()
            np.testing.assert_array_equal(np.fromfile(os.path.join(io1, "logits.f32"), "<f4"), ref)
            tap = meta["taps"]["bridge"]
            t = np.fromfile(os.path.join(io1, tap["file"]), "<f4")
            self.assertEqual(t.size, math.prod(tap["shape"]))


class TestWeightDump(unittest.TestCase):
    def test_roundtrip(self):
        model = seeded_model()
        sd = model.state_dict()
        with tempfile.TemporaryDirectory() as d:
            bin_path = os.path.join(d, "w.bin")
            json_path, index = W.dump(model, bin_path, source="seed 0")
            self.assertEqual(json_path, os.path.join(d, "w.json"))
            with open(json_path) as f:
                idx = json.load(f)
            self.assertEqual(idx["format"], "vilrt-weights")
            self.assertEqual(idx["dtype"], "float32")
            expected = [k for k in sd if not k.endswith("num_batches_tracked")]
            self.assertEqual(list(idx["tensors"]), expected)
            self.assertEqual(idx["count"], len(expected))
            with open(bin_path, "rb") as f:
                raw = f.read()
            self.assertEqual(len(raw), idx["total_bytes"])
            self.assertEqual(hashlib.sha256(raw).hexdigest(), idx["sha256"])
            end = 0
            for name, e in idx["tensors"].items():
                self.assertEqual(e["offset"] % idx["alignment"], 0, name)
                self.assertGreaterEqual(e["offset"], end, name)
                self.assertEqual(e["numel"], math.prod(e["shape"]) if e["shape"] else 1)
                end = e["offset"] + 4 * e["numel"]
            back = W.load(json_path)
            for k in expected:
                np.testing.assert_array_equal(back[k], sd[k].numpy(), err_msg=k)
            n_float = sum(sd[k].numel() for k in expected)
            bn_ch = sum(m.num_features for _, m in _bn_modules(model))
            self.assertEqual(n_float, L.count_params(model)["total"] + 2 * bn_ch)
            mods = idx["modules"]
            self.assertEqual(mods["geo.stage1.0"]["groups"], 16)
            self.assertEqual(mods["geo.stage1.0"]["stride"], [2, 2])
            self.assertEqual(mods["bridge.dw.0"]["kernel_size"], [7, 7])
            self.assertEqual(mods["rgb.stage0.0.1"]["eps"], 0.001)
            self.assertEqual(mods["msfm.0.gate.1"]["eps"], 1e-5)
            self.assertEqual(mods["msfm.4.eca.conv"]["kernel_size"], [5])


if __name__ == "__main__":
    unittest.main()
