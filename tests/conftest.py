import os

# Headless rendering: MuJoCo picks its GL backend when first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
