"""Test-session settings: the tests run headless, so MuJoCo renders through EGL. This must be set
before anything imports mujoco (which reads it once)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
