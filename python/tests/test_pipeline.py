"""Pipeline and encoders on the real frames of the shared data, bit for bit against `vilrt segment`."""
import numpy as np
import pytest

import vilrt
from conftest import run_cli


@pytest.fixture(scope="module")
def pipe(lv_plan):
    return vilrt.Pipeline(lv_plan, backend="cpu")


def _read_png(path, grey=False):
    a = vilrt.read_image(path)  # BGR; a grey PNG comes back with three equal channels
    if grey:
        assert np.array_equal(a[..., 0], a[..., 1]) and np.array_equal(a[..., 0], a[..., 2])
        return a[..., 0]
    return a


def _segment_cli(lv_plan, work, tag, *args):
    out = work / f"segment_{tag}"
    run_cli("segment", "--plan", lv_plan, *args, "-o", out, "--dump-inputs", out / "inputs", "--backend", "cpu")
    return out


def test_lidar_frame_matches_cli(pipe, lv_plan, work, data_dir):
    k = data_dir / "kitti_object"
    img, scan, calib = k / "image_2/000000.png", k / "velodyne/000000.bin", k / "calib/000000.txt"
    r = pipe.segment(img, lidar=scan, calib=calib)
    out = _segment_cli(lv_plan, work, "lidar", "--rgb", img, "--lidar", scan, "--calib", calib)
    assert r.geometry == "adi"
    h, w = r.mask.shape
    assert (h, w) == _read_png(img).shape[:2]
    for name in ("rgb", "geo"):
        cli = np.fromfile(out / "inputs" / f"{name}.f32", dtype="<f4")
        np.testing.assert_array_equal(pipe.last_input(name).ravel(), cli)
    np.testing.assert_array_equal(r.mask, _read_png(out / "mask.png", grey=True))
    np.testing.assert_array_equal(r.overlay, _read_png(out / "overlay.png"))
    assert r.prob.dtype == np.float32 and r.prob.shape == r.mask.shape
    assert r.overlay.shape == (h, w, 3) and r.path.ndim == 2 and r.path.shape[1] == 5
    assert set(r.command) >= {"valid", "v", "omega"}
    assert r.latency["total_ms"] >= r.latency["model_ms"] > 0
    # The ADI encoder on numpy arrays gives the dumped camera-resolution ADI bit for bit.
    adi = vilrt.compute_adi(vilrt.read_kitti_velodyne(scan), vilrt.read_velo_to_image(calib), (h, w))
    np.testing.assert_array_equal(adi.ravel(), np.fromfile(out / "inputs" / "adi.f32", dtype="<f4"))
    # ... and from arrays instead of paths the pipeline gives the same mask.
    r2 = pipe.segment(_read_png(img), lidar=vilrt.read_kitti_velodyne(scan), calib=calib)
    np.testing.assert_array_equal(r2.mask, r.mask)


def test_depth_frame_matches_cli(pipe, lv_plan, work, data_dir):
    t = data_dir / "kitti_road" / "testing"
    img, depth, calib = t / "image_2/um_000000.png", t / "depth_u16/um_000000.png", t / "calib/um_000000.txt"
    r = pipe.segment(img, depth=depth, calib=calib)
    out = _segment_cli(lv_plan, work, "depth", "--rgb", img, "--depth", depth, "--calib", calib)
    assert r.geometry == "depth3"
    np.testing.assert_array_equal(r.mask, _read_png(out / "mask.png", grey=True))
    np.testing.assert_array_equal(pipe.last_input("geo").ravel(), np.fromfile(out / "inputs" / "geo.f32", dtype="<f4"))
    d3 = vilrt.encode_depth3(vilrt.read_depth(depth))
    np.testing.assert_array_equal(np.moveaxis(d3, 2, 0).ravel(), np.fromfile(out / "inputs" / "depth3.f32", dtype="<f4"))
    # depth3 formula on one valid pixel: [2 D_n - 1, 1, 2 (1 - D_n) - 1]
    dm = vilrt.read_depth(depth)
    y, x = np.argwhere((dm > 0) & (dm < 12000))[0]
    dn = dm[y, x] / 12000.0
    np.testing.assert_allclose(d3[y, x], [2 * dn - 1, 1, 2 * (1 - dn) - 1], atol=1e-6)


def test_orfd_frames(pipe, data_dir):
    o = data_dir / "orfd"
    images = sorted(o.rglob("image_data/*.png"))
    assert images, f"no ORFD images under {o}"
    for img in images[:2]:
        seq = img.parent.parent
        depth = seq / "dense_depth" / img.name
        calib = seq / "calib" / (img.stem + ".txt")
        r = pipe.segment(img, depth=depth, depth_format="orfd", calib=calib)
        assert r.geometry == "depth3" and r.mask.shape == r.prob.shape
        assert np.all((r.mask == 0) | (r.mask == 255))


def test_pipeline_bad_input(pipe, data_dir):
    with pytest.raises(vilrt.IoError, match="nope.png"):
        pipe.segment(data_dir / "nope.png")
    with pytest.raises(vilrt.InvalidArgumentError, match="rgb"):
        pipe.segment(np.zeros((10, 10), np.float32))
    img = data_dir / "kitti_object/image_2/000000.png"
    with pytest.raises(vilrt.InvalidArgumentError, match="calib"):
        pipe.segment(img, lidar=np.zeros((5, 4), np.float32))
    with pytest.raises(vilrt.InvalidArgumentError, match="depth is 4x4"):
        pipe.segment(img, depth=np.zeros((4, 4), np.uint16))
    with pytest.raises(vilrt.InvalidArgumentError, match="points"):
        vilrt.compute_adi(np.zeros((3, 3), np.float32), np.zeros((3, 4)), (10, 10))
