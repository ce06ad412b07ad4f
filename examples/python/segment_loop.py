"""A ROS-style perception loop on the vilrt Python API: frames arrive from a directory as a camera
driver would publish them (in timestamp order, at a fixed rate), each is segmented, and the drive
command and the per-stage latency are printed, as a node would publish them.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/segment_loop.py PLAN ../shared/data/orfd/y0613_1242
    PYTHONPATH=build/python /usr/bin/python3 examples/python/segment_loop.py PLAN ../shared/data/kitti_object

A sequence folder holds image_data/ (or image_2/) with, per frame of the same stem, dense_depth/*.png
(ORFD depth, m x 256) or velodyne/*.bin (KITTI LiDAR), and calib/*.txt.
"""
import argparse
import pathlib
import sys
import time

import vilrt


def frames(seq):
    """(stem, kwargs for Pipeline.segment) per frame, in timestamp (name) order, as a camera topic."""
    images = seq / "image_data" if (seq / "image_data").is_dir() else seq / "image_2"
    for img in sorted(images.glob("*.png")):
        kw = {"calib": seq / "calib" / f"{img.stem}.txt"}
        if (seq / "velodyne" / f"{img.stem}.bin").exists():
            kw["lidar"] = seq / "velodyne" / f"{img.stem}.bin"
        elif (seq / "dense_depth" / img.name).exists():
            kw["depth"], kw["depth_format"] = seq / "dense_depth" / img.name, "orfd"
        elif (seq / "depth_u16" / img.name).exists():
            kw["depth"] = seq / "depth_u16" / img.name
        yield img.stem, vilrt.read_image(img), kw


def main():
    ap = argparse.ArgumentParser(description="segment a directory of frames as a camera stream")
    ap.add_argument("plan")
    ap.add_argument("sequence", type=pathlib.Path)
    ap.add_argument("--rate", type=float, default=10.0, help="camera rate in Hz (0: as fast as possible)")
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--max-frames", type=int, default=0)
    ap.add_argument("--save", type=pathlib.Path, help="write each overlay as DIR/<stem>.png")
    a = ap.parse_args()

    pipe = vilrt.Pipeline(a.plan, backend=a.backend)  # load once, before the loop
    print(pipe.describe())
    period = 1.0 / a.rate if a.rate > 0 else 0.0
    next_t = time.monotonic()
    n = 0
    for stem, bgr, kw in frames(a.sequence):
        if a.max_frames and n >= a.max_frames:
            break
        try:
            r = pipe.segment(bgr, **kw)
        except vilrt.Error as e:  # a bad frame is reported and skipped; the node keeps running
            print(f"frame {stem}: skipped ({e})", file=sys.stderr)
            continue
        c, l = r.command, r.latency
        cmd = f"v {c['v']:.2f} m/s omega {c['omega']:+.3f} rad/s" if c["valid"] else "no command (no path)"
        print(f"frame {stem} [{r.geometry}] road {(r.mask > 0).mean():5.1%} | {cmd} | "
              f"pre {l['preprocess_ms']:.1f} (geo {l['geometry_ms']:.1f}, rgb {l['rgb_ms']:.1f}) "
              f"model {l['model_ms']:.1f} post {l['postprocess_ms']:.1f} total {l['total_ms']:.1f} ms")
        if a.save:
            a.save.mkdir(parents=True, exist_ok=True)
            vilrt.write_png(a.save / f"{stem}.png", r.overlay)
        n += 1
        if period:
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))
    print(f"{n} frame(s)")
    return 0 if n else 1


if __name__ == "__main__":
    sys.exit(main())
