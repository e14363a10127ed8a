"""flexarm_mj: robust gain-scheduled H∞ control of a two-link flexible manipulator, with
MuJoCo as the high-fidelity evaluation plant.

The public API is importable from the package root (``from flexarm_mj import RunSpec,
simulate``); names load lazily (PEP 562), so importing the package, or running
``flexarm --help``, costs no scipy, python-control or MuJoCo import until a name that needs
them is used. Layers, bottom up: ``model`` (parameters, beam, assumed-modes arm, reference,
linearization), ``robust`` (NCF synthesis, norms, LPV certificates), ``design`` (the
loop-shaping design on the arm), ``scheduling`` (the paper's law and its rivals),
``controllers`` and ``plants`` (what the loop drives, behind ``protocols``),
``simulation`` (the loop, runs), ``analysis``, ``output`` (plots, video), ``studies``,
``apps`` (the command line, ``reproduce``).

Importing the package selects headless rendering (MUJOCO_GL=egl) unless the user chose a
backend, since mujoco reads the variable when it is first imported.
"""

import importlib
import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.2.0"

#: public name -> module that defines it
_API = {
    # model
    "ArmParams": "flexarm_mj.model.params", "LinkParams": "flexarm_mj.model.params",
    "seed_params": "flexarm_mj.model.params", "param_names": "flexarm_mj.model.params",
    "load_params_file": "flexarm_mj.model.params",
    "AssumedModesArm": "flexarm_mj.model.arm", "TipLine": "flexarm_mj.model.trajectory",
    "ReferenceMotion": "flexarm_mj.model.trajectory", "frozen_plant": "flexarm_mj.model.linearize",
    # robust
    "ncf_synthesis": "flexarm_mj.robust", "gamma_min": "flexarm_mj.robust", "ncf_margin": "flexarm_mj.robust",
    "gap_metric": "flexarm_mj.robust", "nu_gap": "flexarm_mj.robust", "hinf_norm": "flexarm_mj.robust",
    "rate_certificate": "flexarm_mj.robust.lpv",
    # design and scheduling
    "DesignSpec": "flexarm_mj.design", "paper_spec": "flexarm_mj.design", "ArmDesign": "flexarm_mj.design",
    "SchedulingDomain": "flexarm_mj.scheduling", "PaperScheduler": "flexarm_mj.scheduling",
    "frozen_stability_report": "flexarm_mj.scheduling",
    # controllers, plants, protocols
    "Controller": "flexarm_mj.protocols", "Plant": "flexarm_mj.protocols", "BaseController": "flexarm_mj.protocols",
    "SENSOR_NAMES": "flexarm_mj.protocols", "SENSOR_UNITS": "flexarm_mj.protocols",
    "ControllerContext": "flexarm_mj.controllers", "ControllerBank": "flexarm_mj.controllers",
    "FeedForward": "flexarm_mj.controllers", "FeedbackController": "flexarm_mj.controllers",
    "AnalyticPlant": "flexarm_mj.plants", "MujocoPlant": "flexarm_mj.plants.mujoco",
    # registry
    "ControllerSpec": "flexarm_mj.registry", "PlantSpec": "flexarm_mj.registry",
    "register_controller": "flexarm_mj.registry", "register_plant": "flexarm_mj.registry",
    "unregister": "flexarm_mj.registry", "parse_controller": "flexarm_mj.registry",
    "parse_plant": "flexarm_mj.registry", "controller_names": "flexarm_mj.registry",
    "plant_names": "flexarm_mj.registry",
    # simulation
    "RunSpec": "flexarm_mj.simulation", "simulate": "flexarm_mj.simulation", "run_loop": "flexarm_mj.simulation",
    "LoopOptions": "flexarm_mj.simulation", "LoopResult": "flexarm_mj.simulation",
    # studies, outputs, apps
    "StudySpec": "flexarm_mj.studies", "load_spec": "flexarm_mj.studies", "sweep": "flexarm_mj.studies",
    "render_result": "flexarm_mj.output.render", "certify_design": "flexarm_mj.analysis.certify",
    "reproduce": "flexarm_mj.apps.reproduce",
    # errors
    "FlexarmError": "flexarm_mj.errors", "ParameterError": "flexarm_mj.errors",
    "NumericalError": "flexarm_mj.errors", "SimulationDiverged": "flexarm_mj.errors",
    "RenderError": "flexarm_mj.errors",
}

__all__ = sorted(_API) + ["__version__"]


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'flexarm_mj' has no attribute {name!r}")


def __dir__():
    return __all__
