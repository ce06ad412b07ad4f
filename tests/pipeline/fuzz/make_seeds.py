#!/usr/bin/python3
"""Writes the sensor fuzz seed corpus (tests/pipeline/fuzz/corpus) from the real frames in
../shared/data: the first byte of each seed picks the reader (sensor_fuzz.h), the rest is a small
piece of a real file (a scan's first 10 points, whole calib files, 16-bit crops of the depth PNGs)
and a few eval dataset layouts. Run by hand: /usr/bin/python3 tests/pipeline/fuzz/make_seeds.py"""
import io, os, sys
from PIL import Image

here = os.path.dirname(os.path.abspath(__file__))
data = os.path.join(here, "..", "..", "..", "..", "shared", "data")
out = os.path.join(here, "corpus")
os.makedirs(out, exist_ok=True)
VELO, KCAL, OCAL, KDEP, ODEP, DSET = range(6)

def put(name, reader, body):
    with open(os.path.join(out, name), "wb") as f:
        f.write(bytes([reader]) + body)

def rd(rel):
    with open(os.path.join(data, rel), "rb") as f:
        return f.read()

put("velodyne_10pts", VELO, rd("kitti_object/velodyne/000000.bin")[:160])
put("velodyne_empty", VELO, b"")
put("kitti_calib_object", KCAL, rd("kitti_object/calib/000000.txt"))
put("kitti_calib_road", KCAL, rd("kitti_road/calib/um_000000.txt"))
put("orfd_calib", OCAL, rd("orfd/y0613_1242/calib/1623721491895.txt"))
for reader, rel, name in [(KDEP, "kitti_road/testing/depth_u16/um_000000.png", "kitti_depth_crop"),
                          (ODEP, "orfd/y0613_1242/dense_depth/1623721491895.png", "orfd_depth_crop")]:
    im = Image.open(os.path.join(data, rel))
    w, h = im.size
    crop = im.crop((w // 2, h // 2, w // 2 + 24, h // 2 + 12))
    b = io.BytesIO()
    crop.save(b, format="PNG")
    put(name, reader, b.getvalue())
calib = rd("kitti_road/calib/um_000000.txt").replace(b"\n", b"\x01")
put("dataset_kitti", DSET, b"\x00" + b"image_2/um_000000.png\tx\ngt_image_2/um_road_000000.png\ty\ncalib/um_000000.txt\t" + calib + b"\n")
put("dataset_orfd", DSET, b"\x01" + b"image_data/1.png\t\ngt_image/1_fillcolor.png\t\ndense_depth/1.png\t\ncalib/1.txt\tcam_K: 1 0 0\n")
put("dataset_dirs", DSET, b"\x00" + b"image_2/\nvelodyne/\ncalib/\n")
print(f"wrote {len(os.listdir(out))} seeds to {out}")
