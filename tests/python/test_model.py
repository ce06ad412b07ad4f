"""LiteViLNet reference model: structure, counts, forward, init, checkpoints."""

import os
import tempfile
import unittest

import torch
import torch.nn as nn

from _common import L, TEST_H, TEST_W, seeded_model, trace_macs


def _inputs(h=TEST_H, w=TEST_W, seed=7):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(1, 3, h, w, generator=g), torch.randn(1, 3, h, w, generator=g)


class TestParamCounts(unittest.TestCase):
    def setUp(self):
        self.counts = L.count_params(seeded_model())

    def test_parts(self):
        c = self.counts
        self.assertEqual(c["total"], 14_039_247)
        self.assertEqual(c["rgb"], 2_971_952)
        self.assertEqual(c["geo"], 120_528)
        self.assertEqual(c["bridge"], 254_464)
        self.assertEqual(c["aux"], 115)
        self.assertEqual(c["head"], 17)
        self.assertEqual(c["decoder"], 333_184)
        self.assertEqual(c["msfm"], 10_358_987)
        self.assertTrue(10_350_000 <= c["msfm"] <= 10_365_000)
        self.assertEqual(sum(c[f"msfm.{l}"] for l in range(5)), c["msfm"])
        self.assertEqual(sum(c[p] for p in L.PARTS), c["total"])
        for k, v in L.EXPECTED_PARAMS.items():
            self.assertEqual(c[k], v, k)

    def test_rgb_stages_are_torchvision_slices(self):
        m = seeded_model()
        per_stage = [sum(p.numel() for p in getattr(m.rgb, f"stage{s}").parameters())
                     for s in range(5)]
        self.assertEqual(per_stage, [928, 7880, 52312, 731368, 2179464])
        # children keep their torchvision `features` indices
        self.assertEqual([list(getattr(m.rgb, f"stage{s}")._modules) for s in range(5)],
                         [[str(i) for i in range(a, b)] for a, b in L.RGB_SPLITS])

    def test_choices(self):
        m = seeded_model()
        self.assertEqual([L.eca_kernel_size(c // 2) for c in L.WIDTHS], [3, 3, 3, 3, 5])
        self.assertEqual([ms.eca.conv.kernel_size[0] for ms in m.msfm], [3, 3, 3, 3, 5])
        self.assertEqual([ms.ca.conv1.out_channels for ms in m.msfm], [8, 8, 8, 8, 30])
        for ms in m.msfm:
            self.assertIsNone(ms.eca.conv.bias)
            self.assertIsNone(ms.gate[0].bias)
            self.assertEqual(ms.gate[0].kernel_size, (1, 1))
            self.assertEqual(ms.cma.norm.eps, 1e-5)
        # no conv bias where a BN follows (geo, bridge, decoder, MSFM conv-BN groups)
        for name, mod in m.named_modules():
            if isinstance(mod, nn.Sequential):
                kids = list(mod)
                for a, b in zip(kids, kids[1:]):
                    if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d):
                        self.assertIsNone(a.bias, name)
        self.assertEqual([a.in_channels for a in m.aux], [64, 32, 16])
        self.assertEqual([b.skip.out_channels for b in m.decoder.up], [64, 32, 16, 16])

    def test_names(self):
        sd = seeded_model().state_dict()
        for k in ["rgb.stage0.0.0.weight", "rgb.stage1.2.block.0.0.weight",
                  "rgb.stage4.16.0.weight", "geo.stem.0.weight", "geo.stem.4.running_var",
                  "geo.stage4.3.weight", "msfm.0.reduce.weight", "msfm.0.reduce.bias",
                  "msfm.0.rgb_conv.0.weight", "msfm.0.geo_conv.1.running_mean",
                  "msfm.4.eca.conv.weight", "msfm.0.ca.conv1.weight", "msfm.0.ca.bn1.weight",
                  "msfm.0.ca.conv_h.bias", "msfm.0.ca.conv_w.weight",
                  "msfm.0.cma.wq.weight", "msfm.0.cma.wk.weight", "msfm.0.cma.wv.bias",
                  "msfm.0.cma.wo.weight", "msfm.0.cma.norm.weight", "msfm.0.gate.0.weight",
                  "msfm.0.gate.1.running_var", "msfm.0.fuse.0.weight", "msfm.0.fuse.1.bias",
                  "bridge.down.0.weight", "bridge.down.1.weight", "bridge.dw.0.weight",
                  "bridge.dw.1.running_mean", "bridge.up.0.weight", "bridge.up.1.bias",
                  "decoder.bottleneck.weight", "decoder.bottleneck.bias",
                  "decoder.up.0.skip.weight", "decoder.up.0.conv.0.weight",
                  "decoder.up.3.conv.4.running_var", "head.weight", "head.bias",
                  "aux.0.weight", "aux.2.bias"]:
            self.assertIn(k, sd)
        self.assertEqual(tuple(sd["bridge.dw.0.weight"].shape), (128, 1, 7, 7))
        self.assertEqual(tuple(sd["msfm.4.fuse.0.weight"].shape), (960, 480, 3, 3))


class TestForward(unittest.TestCase):
    def test_eval_shape_finite_deterministic(self):
        m = seeded_model()
        rgb, geo = _inputs()
        with torch.no_grad():
            a = m(rgb, geo)
            b = m(rgb, geo)
        self.assertEqual(tuple(a.shape), (1, 1, TEST_H, TEST_W))
        self.assertTrue(torch.isfinite(a).all())
        self.assertTrue(torch.equal(a, b))
        self.assertGreater(float(a.std()), 1e-3)  # not a constant map
        # a fresh model from the same seed gives the same bits
        m2 = L.build_model(seed=L.DEFAULT_SEED)
        with torch.no_grad():
            self.assertTrue(torch.equal(m2(rgb, geo), a))

    def test_seed_changes_weights(self):
        a = seeded_model(0).state_dict()["msfm.2.cma.wq.weight"]
        b = seeded_model(1).state_dict()["msfm.2.cma.wq.weight"]
        self.assertFalse(torch.equal(a, b))

    def test_bn_stats_nontrivial(self):
        for name, mod in seeded_model().named_modules():
            if isinstance(mod, nn.BatchNorm2d):
                rv, rm = mod.running_var, mod.running_mean
                self.assertTrue(((rv >= 0.5) & (rv <= 2.0)).all(), name)
                self.assertGreater(float(rm.abs().max()), 0.0, name)
                self.assertGreater(float((mod.weight - 1).abs().max()), 0.0, name)
                self.assertGreater(float(mod.bias.abs().max()), 0.0, name)

    def test_features_and_taps(self):
        m = seeded_model()
        rgb, geo = _inputs()
        with torch.no_grad():
            t = m.forward_features(rgb, geo)
        for l, c in enumerate(L.WIDTHS):
            s = 2 ** (l + 1)
            shp = (1, c, TEST_H // s, TEST_W // s)
            self.assertEqual(tuple(t[f"rgb.stage{l}"].shape), shp)
            self.assertEqual(tuple(t["geo.stem" if l == 0 else f"geo.stage{l}"].shape), shp)
            self.assertEqual(tuple(t[f"msfm.{l}"].shape), shp)
        self.assertEqual([t[f"decoder.up.{i}"].shape[1] for i in range(4)], [64, 32, 16, 16])
        self.assertNotIn("aux.0", t)

    def test_cma_matches_dense_formula(self):
        torch.manual_seed(3)
        cma = L.CrossModalAttention(12).eval()
        r, g = torch.randn(2, 12, 5, 7), torch.randn(2, 12, 5, 7)
        with torch.no_grad():
            got = cma(r, g)
            q = cma.wq(r.mean((2, 3)))[:, None, :]                       # B,1,d
            k = cma.wk(g).flatten(2).transpose(1, 2)                      # B,N,d
            v = cma.wv(g).flatten(2)                                      # B,d,N
            a = torch.softmax(q @ k.transpose(1, 2) / 12 ** 0.5, -1)      # B,1,N
            c = cma.norm(cma.wo((v @ a.transpose(1, 2))[..., 0]))
            ref = r + c[:, :, None, None]
        torch.testing.assert_close(got, ref, rtol=1e-5, atol=1e-5)

    def test_coord_att_matches_official_layout(self):
        torch.manual_seed(4)
        ca = L.CoordAtt(20).eval()
        with torch.no_grad():
            ca.bn1.running_mean.uniform_(-0.2, 0.2)
            ca.bn1.running_var.uniform_(0.5, 2)
            x = torch.randn(1, 20, 6, 9)
            n, c, h, w = x.shape
            x_h = nn.AdaptiveAvgPool2d((None, 1))(x)
            x_w = nn.AdaptiveAvgPool2d((1, None))(x).permute(0, 1, 3, 2)
            y = ca.act(ca.bn1(ca.conv1(torch.cat([x_h, x_w], 2))))
            yh, yw = torch.split(y, [h, w], 2)
            ref = x * ca.conv_w(yw.permute(0, 1, 3, 2)).sigmoid() * ca.conv_h(yh).sigmoid()
            torch.testing.assert_close(ca(x), ref, rtol=1e-5, atol=1e-6)

    def test_train_mode_returns_aux(self):
        m = L.build_model(seed=5, eval_mode=False)
        rgb, geo = _inputs()
        logits, aux = m(rgb, geo)
        self.assertEqual(tuple(logits.shape), (1, 1, TEST_H, TEST_W))
        self.assertEqual([tuple(a.shape) for a in aux],
                         [(1, 1, TEST_H // s, TEST_W // s) for s in (16, 8, 4)])

    def test_bad_input(self):
        m = seeded_model()
        with self.assertRaises(ValueError):
            m(torch.zeros(1, 3, 100, 320), torch.zeros(1, 3, 100, 320))
        with self.assertRaises(ValueError):
            m(torch.zeros(1, 3, 96, 320), torch.zeros(1, 3, 64, 320))


class TestCheckpoint(unittest.TestCase):
    def test_roundtrip_and_wrappers(self):
        src = L.build_model(seed=11)
        sd = src.state_dict()
        rgb, geo = _inputs(64, 96)
        with torch.no_grad():
            ref = src(rgb, geo)
        with tempfile.TemporaryDirectory() as d:
            variants = {
                "plain.pth": sd,
                "wrapped.pth": {"epoch": 3, "state_dict": sd},
                "dp.pth": {"model": {"module." + k: v for k, v in sd.items()}},
            }
            for fname, obj in variants.items():
                p = os.path.join(d, fname)
                torch.save(obj, p)
                m = L.build_model(checkpoint=p)
                with torch.no_grad():
                    self.assertTrue(torch.equal(m(rgb, geo), ref), fname)
            bad = dict(sd)
            bad.pop("head.bias")
            bad["extra.weight"] = torch.zeros(1)
            p = os.path.join(d, "bad.pth")
            torch.save(bad, p)
            with self.assertRaises(RuntimeError) as cm:
                L.build_model(checkpoint=p)
            self.assertIn("head.bias", str(cm.exception))
            self.assertIn("extra.weight", str(cm.exception))


class TestMacs(unittest.TestCase):
    def test_hooks_match_trace(self):
        m = seeded_model()
        hooks = L.count_macs(m, TEST_H, TEST_W)
        traced = trace_macs(m, TEST_H, TEST_W)
        self.assertEqual(dict(hooks), traced)

    def test_full_resolution(self):
        c = L.count_macs(seeded_model(), 384, 1248)
        self.assertAlmostEqual(c["conv_linear"] / 1e9, 10.01, delta=0.005)
        self.assertAlmostEqual(c["total"] / 1e9, 10.17, delta=0.01)
        self.assertEqual(c["conv"], 10_006_305_216)
        self.assertEqual(c["total"], 10_166_358_228)


if __name__ == "__main__":
    unittest.main()
