"""`cmake --install` puts the package into the prefix's site-packages, importable from there."""
import os
import shutil
import subprocess
import sys


from conftest import SOURCE_DIR, WORK


def test_install_component(work):
    build = os.environ.get("VILRT_BUILD_DIR", str(SOURCE_DIR / "build"))
    cmake = os.environ.get("VILRT_CMAKE", "cmake")
    prefix = WORK / "install"
    shutil.rmtree(prefix, ignore_errors=True)
    r = subprocess.run([cmake, "--install", build, "--prefix", str(prefix), "--component", "python"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    inits = list(prefix.rglob("vilrt/__init__.py"))
    assert len(inits) == 1 and list(prefix.rglob("vilrt/_vilrt*.so")) and list(prefix.rglob("vilrt/__init__.pyi"))
    site = inits[0].parent.parent
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    r = subprocess.run([sys.executable, "-c", "import vilrt; print(vilrt.__file__); print(vilrt.__version__)"],
                       capture_output=True, text=True, env=env, cwd=str(work))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith(str(site))
