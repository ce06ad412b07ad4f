"""The example of docs/python.md runs as written (from the checkout) and saves the overlay."""
import os
import re
import subprocess
import sys

import numpy as np

import vilrt
from conftest import SOURCE_DIR


def test_docs_example_runs():
    text = (SOURCE_DIR / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "docs/python.md has no python example"
    overlay = SOURCE_DIR / "build" / "python-example" / "overlay.png"
    if overlay.exists():
        overlay.unlink()
    r = subprocess.run([sys.executable, "-c", blocks[0]], cwd=SOURCE_DIR, capture_output=True, text=True,
                       env=dict(os.environ))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "road " in r.stdout and "total" in r.stdout
    img = vilrt.read_image(overlay)
    frame = vilrt.read_image(SOURCE_DIR.parent / "shared" / "data" / "kitti_object" / "image_2" / "000000.png")
    assert img.shape == frame.shape and img.dtype == np.uint8
