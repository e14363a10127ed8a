"""flexarm_mj: robust gain-scheduled H∞ control of a two-link flexible manipulator, with
MuJoCo as the high-fidelity evaluation plant.

Importing the package selects headless rendering (MUJOCO_GL=egl) unless the user chose a
backend, since mujoco reads the variable when it is first imported.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
