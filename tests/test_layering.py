"""`reduced` never imports mujoco or mjsim (the dependency points one way), including the engine
interface, the execution layer and the task functions."""
import subprocess
import sys


def test_reduced_does_not_import_mujoco_or_mjsim():
    code = ("import sys, reduced, reduced.engine, reduced.execution, reduced.tasks, reduced.sweep, reduced.io, "
            "reduced.plots; bad = [m for m in sys.modules if m == 'mujoco' or m.startswith(('mujoco.', 'mjsim'))]; "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"reduced imported {r.stdout.strip()}"
