"""examples/python/segment_loop.py runs on the ORFD sequence (depth frames, as a camera stream)."""
import os
import subprocess
import sys

from conftest import SOURCE_DIR


def _loop(plan, seq, n):
    r = subprocess.run([sys.executable, str(SOURCE_DIR / "examples/python/segment_loop.py"), str(plan), str(seq),
                        "--rate", "0", "--max-frames", str(n)], capture_output=True, text=True, env=dict(os.environ))
    assert r.returncode == 0, r.stdout + r.stderr
    lines = [l for l in r.stdout.splitlines() if l.startswith("frame ")]
    assert len(lines) == n, r.stdout + r.stderr
    assert all("total" in l and "model" in l for l in lines)
    return lines


def test_loop_orfd_depth(lv_plan, data_dir):
    lines = _loop(lv_plan, data_dir / "orfd" / "y0613_1242", 2)
    assert all("[depth3]" in l for l in lines)
