"""Packaging: the MJCF folder ships as package data of mjsim (mjsim/models), not as a top-level `models`.

The checkout keeps the XML files in the top-level ``models/``; pyproject.toml maps that folder onto the
package ``mjsim.models`` (``package-dir``), so a wheel holds ``mjsim/models/*.xml`` and installs no
top-level package named ``models`` (which would collide with other projects' ``models``).
"""
import importlib.util
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Wall-clock limit of the wheel build [s]: ~3 s without build isolation, ~9 s with it (measured, offline
#: from the local package index); beyond this the build backend is being fetched from a slow index.
BUILD_TIMEOUT = 120

#: pip output that means the build backend (setuptools >= 68 and wheel) cannot be had here, not that the
#: project's configuration is broken: then the test skips.
_UNAVAILABLE = ("No matching distribution found", "Could not find a version that satisfies",
                "invalid command 'bdist_wheel'", "NewConnectionError", "Network is unreachable",
                "Temporary failure in name resolution")


def _backend_in_this_env() -> bool:
    """True when this environment's setuptools can build a wheel itself (no build isolation needed)."""
    try:
        import setuptools
    except ImportError:
        return False
    major, minor = (int(v) for v in setuptools.__version__.split(".")[:2])
    # setuptools >= 70.1 has bdist_wheel built in; older ones need the `wheel` package
    return (major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None


def _copy_sources(dest: Path) -> None:
    """Copy what the build reads (pyproject.toml, the readme and the packages' folders) to ``dest``, so
    building writes its build/ and egg-info there and not into the checkout."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    tool = config["tool"]["setuptools"]
    package_dir = tool.get("package-dir", {})
    shutil.copy2(ROOT / "pyproject.toml", dest)
    shutil.copy2(ROOT / config["project"]["readme"], dest)
    for package in tool["packages"]:
        folder = package_dir.get(package, package.replace(".", "/")).split("/")[0]
        if not (dest / folder).exists():
            shutil.copytree(ROOT / folder, dest / folder, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


@pytest.fixture(scope="module")
def wheel_names(tmp_path_factory) -> list:
    """File list of a wheel built from (a copy of) this checkout; skips if no build backend is available."""
    src = tmp_path_factory.mktemp("src")
    out = tmp_path_factory.mktemp("wheel")
    _copy_sources(src)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--disable-pip-version-check", "-q", "-w", str(out)]
    if _backend_in_this_env():
        cmd.append("--no-build-isolation")
    try:
        run = subprocess.run(cmd + [str(src)], capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    except subprocess.TimeoutExpired:
        pytest.skip(f"building the wheel took over {BUILD_TIMEOUT} s (fetching setuptools/wheel from a slow index?)")
    log = run.stdout + run.stderr
    if run.returncode != 0:
        why = [line.strip() for line in log.splitlines() if any(s in line for s in _UNAVAILABLE)]
        if why:
            pytest.skip("cannot build a wheel here: no setuptools >= 68 with wheel in this environment and none "
                        f"to fetch (offline?). pip said: {why[0][:300]}")
        pytest.fail(f"pip wheel failed:\n{log}")
    wheels = list(out.glob("sliding_sleeve-*.whl"))
    assert len(wheels) == 1, log
    with zipfile.ZipFile(wheels[0]) as zf:
        names = zf.namelist()
        top_level = [zf.read(n).decode().split() for n in names if n.endswith(".dist-info/top_level.txt")]
    return names, top_level


def test_wheel_ships_the_mjcf_files_inside_mjsim(wheel_names):
    names, top_level = wheel_names
    for xml in sorted((ROOT / "models").glob("*.xml")) + [ROOT / "models" / "README.md"]:
        assert f"mjsim/models/{xml.name}" in names
    assert "mjsim/models/sleeve.xml" in names and "mjsim/models/scene.xml" in names
    assert not [n for n in names if n.startswith("models/")]
    assert all("models" not in t for t in top_level), top_level
    assert "reduced/dynamics.py" in names and "mjsim/builder.py" in names


def test_model_dir_holds_the_mjcf_files():
    """MODEL_DIR resolves (package data when mjsim.models is importable, else the checkout's models/)."""
    pytest.importorskip("mujoco")
    from mjsim.builder import MODEL_DIR, SCENE_XML

    assert SCENE_XML.is_file() and (MODEL_DIR / "sleeve.xml").is_file()
    assert SCENE_XML.parent == MODEL_DIR
