"""The equivalence zoo (models/python/zoo) is equivalent: given the canonical form's weights, every
variant computes the canonical form's output (blocks and whole networks), with the same parameter
count. The weights are carried over by state_dict order (the zoo keeps the canonical module order;
a Linear weight takes a 1x1 conv's values, reshaped)."""

import os
import sys
import unittest

import torch

from _common import L, MODEL_DIR, TEST_H, TEST_W, seeded_model

sys.path.insert(0, os.path.join(MODEL_DIR, "zoo"))
import blocks as B  # noqa: E402
import networks as N  # noqa: E402

REL_TOL = 1e-5
# The SE variants with a Sigmoid gate are the Sigmoid configuration, not the canonical HardSigmoid one.
NOT_EQUIVALENT = {("se", "conv_sigmoid"), ("se", "linear_mean")}


def ordered_keys(m: torch.nn.Module, prefix: str = ""):
    """dst's state_dict keys in the canonical order: a module's CANONICAL_ORDER where it gives one,
    else the state_dict order (own parameters and buffers, then the children)."""
    if hasattr(m, "CANONICAL_ORDER"):
        return [prefix + k for k in m.CANONICAL_ORDER]
    keys = [prefix + k for k, _ in m.named_parameters(recurse=False)]
    keys += [prefix + k for k, b in m.named_buffers(recurse=False) if b is not None]
    for name, c in m.named_children():
        keys += ordered_keys(c, prefix + name + ".")
    return keys


def carry_weights(src: torch.nn.Module, dst: torch.nn.Module) -> None:
    s, d = list(src.state_dict().values()), dst.state_dict()
    keys = ordered_keys(dst)
    if len(s) != len(d) or sorted(keys) != sorted(d):
        raise AssertionError(f"{type(dst).__name__}: {len(d)} state entries, canonical {len(s)}")
    new = {}
    for k, v in zip(keys, s):
        t = d[k]
        if t.numel() != v.numel():
            raise AssertionError(f"{type(dst).__name__}.{k}: {tuple(t.shape)} vs canonical {tuple(v.shape)}")
        new[k] = v.reshape(t.shape).clone()
    dst.load_state_dict(new)


def rel_err(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).abs().max() / b.abs().max().clamp_min(1e-30))


class ZooBlocks(unittest.TestCase):
    def test_every_variant_computes_the_canonical_block(self):
        d, h, w = 20, 12, 20
        g = torch.Generator().manual_seed(5)
        checked = 0
        for fam, (names, variants) in B.FAMILIES.items():
            canon = B.init_block(B.make(fam, "canonical", d), seed=42)
            ins = [torch.randn(1, d, h, w, generator=g) for _ in names]
            with torch.no_grad():
                want = canon(*ins)
            for var in variants:
                if var == "canonical" or (fam, var) in NOT_EQUIVALENT:
                    continue
                with self.subTest(family=fam, variant=var):
                    m = B.make(fam, var, d).eval()
                    self.assertEqual(sum(p.numel() for p in m.parameters()),
                                     sum(p.numel() for p in canon.parameters()))
                    carry_weights(canon, m)
                    with torch.no_grad():
                        got = m(*ins)
                    self.assertEqual(got.shape, want.shape)
                    self.assertLessEqual(rel_err(got, want), REL_TOL)
                    checked += 1
        self.assertGreaterEqual(checked, 20)


class ZooNetworks(unittest.TestCase):
    def test_variants_compute_litevilnet_with_its_weights(self):
        canon = seeded_model()
        g = torch.Generator().manual_seed(9)
        rgb, geo = torch.randn(1, 3, TEST_H, TEST_W, generator=g), torch.randn(1, 3, TEST_H, TEST_W, generator=g)
        with torch.no_grad():
            want = canon(rgb, geo)
        for var in ("net_a", "net_b", "net_c"):
            with self.subTest(variant=var):
                m = N.VARIANTS[var]()
                self.assertEqual(sum(p.numel() for p in m.parameters()), L.EXPECTED_PARAMS["total"])
                carry_weights(canon, m)
                m.eval()
                with torch.no_grad():
                    got = m(rgb, geo)
                self.assertEqual(got.shape, want.shape)
                self.assertLessEqual(rel_err(got, want), 1e-4)


if __name__ == "__main__":
    unittest.main()
