"""The command line starts without its heavy dependencies (the time itself is measured by
benchmarks/startup.py, not here: this machine is shared)."""

import subprocess
import sys

HEAVY = ("numba", "scipy", "cma", "matplotlib", "mujoco", "ray", "gymnasium")


def test_the_command_line_and_the_package_import_no_heavy_dependency():
    probe = f"import sys, groupps, groupps.cli; print(sorted(set({HEAVY!r}) & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "[]"


def test_the_list_of_commands_imports_not_even_numpy():
    probe = (
        "import sys, groupps.cli\n"
        "try:\n    groupps.cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
        f"print(sorted(set({(*HEAVY, 'numpy')!r}) & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_the_public_names_still_import():
    probe = "from groupps import GrouPS, fit_group_factor_analysis, make_task; print(GrouPS.__name__)"
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "GrouPS"
