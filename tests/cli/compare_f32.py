"""Compares raw float32 tensors: every FILE in DIR_A against DIR_B/FILE, normwise.

    compare_f32.py DIR_A DIR_B TOL

Prints one line per file with max |a - b| / max |b| and fails (exit 1) when any exceeds TOL, when a
file is missing or sizes differ, or when DIR_A holds no .f32 file.
"""
import array
import pathlib
import sys


def load(path):
    a = array.array("f")
    a.frombytes(path.read_bytes())
    return a


def main():
    dir_a, dir_b, tol = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), float(sys.argv[3])
    files = sorted(dir_a.glob("*.f32"))
    if not files:
        print(f"no .f32 files in {dir_a}")
        return 1
    bad = 0
    for fa in files:
        fb = dir_b / fa.name
        if not fb.exists():
            print(f"{fa.name}: missing in {dir_b}")
            bad += 1
            continue
        a, b = load(fa), load(fb)
        if len(a) != len(b):
            print(f"{fa.name}: {len(a)} vs {len(b)} values")
            bad += 1
            continue
        diff = max(abs(x - y) for x, y in zip(a, b))
        scale = max(max(abs(y) for y in b), 1e-30)
        rel = diff / scale
        ok = rel <= tol
        bad += not ok
        print(f"{fa.name}: {len(a)} values, max abs diff {diff:.3g}, normwise {rel:.3g} (tolerance {tol:g}) {'ok' if ok else 'FAIL'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
