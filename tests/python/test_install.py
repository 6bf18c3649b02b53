"""The documented install: a venv with --system-site-packages (Debian's numpy and
setuptools), `pip install --no-build-isolation --no-index ports/python`, offline.
The installed module gives the same depth as the one `make python` built."""
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import BUILD, ROOT, bits, read_pnm

PYTHON = "/usr/bin/python3"


def test_pip_install_into_venv(dhpsf_mod, scene, tmp_path):
    if subprocess.run([PYTHON, "-c", "import ensurepip, venv"], capture_output=True).returncode != 0:
        pytest.fail("python3-venv is not installed (make deps installs it)")
    venv = tmp_path / "venv"
    subprocess.run([PYTHON, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # the installed module, not build/python
    env["DHPSF_B"] = BUILD
    env["PIP_NO_INDEX"] = "1"
    p = subprocess.run([py, "-m", "pip", "install", "--no-build-isolation", "--no-index",
                        os.path.join(ROOT, "ports", "python")],
                       capture_output=True, text=True, env=env, cwd=str(tmp_path))
    assert p.returncode == 0, p.stdout + p.stderr
    out = tmp_path / "depth.npy"
    script = (
        "import sys, numpy as np, dhpsf\n"
        "assert dhpsf.__file__.startswith(sys.prefix), dhpsf.__file__\n"
        "frame = np.load(sys.argv[1])\n"
        "np.save(sys.argv[3], dhpsf.process(frame, sys.argv[2]).depth)\n"
    )
    frame_path = tmp_path / "frame.npy"
    np.save(frame_path, read_pnm(scene["grey8"]))
    p = subprocess.run([py, "-c", script, str(frame_path), scene["cal"], str(out)], capture_output=True,
                       text=True, env=env, cwd=str(tmp_path))
    assert p.returncode == 0, p.stdout + p.stderr
    ref = dhpsf_mod.process(read_pnm(scene["grey8"]), scene["cal"]).depth
    assert np.array_equal(bits(np.load(out)), bits(ref))
