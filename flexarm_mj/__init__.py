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

import importlib.abc
import importlib.util
import os
import sys

from flexarm_mj._lazy import lazy_exports

os.environ.setdefault("MUJOCO_GL", "egl")


def _point_mediapy_at_ffmpeg(mediapy) -> None:
    """mediapy looks for an `ffmpeg` on PATH; imageio-ffmpeg (a dependency) ships one."""
    try:
        import imageio_ffmpeg

        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):  # no bundled binary for this platform: mediapy keeps its own search
        return
    mediapy.set_ffmpeg(exe)


class _MediapyHook(importlib.abc.MetaPathFinder):
    """When mediapy is imported (after this package), point it at imageio-ffmpeg's binary,
    so that ``mediapy.read_video`` reads the videos this package writes; costs nothing
    until then (mediapy itself takes over a second to import)."""

    def find_spec(self, name, path=None, target=None):
        if name != "mediapy":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_and_point(module):
            exec_module(module)
            _point_mediapy_at_ffmpeg(module)

        spec.loader.exec_module = exec_and_point
        return spec


if "mediapy" in sys.modules:
    _point_mediapy_at_ffmpeg(sys.modules["mediapy"])
elif not any(isinstance(f, _MediapyHook) for f in sys.meta_path):
    sys.meta_path.insert(0, _MediapyHook())

__version__ = "0.5.0"

#: public name -> module that defines it
_API = {
    # model
    "ArmParams": "flexarm_mj.model.params", "LinkParams": "flexarm_mj.model.params",
    "seed_params": "flexarm_mj.model.params", "param_names": "flexarm_mj.model.params",
    "load_params_file": "flexarm_mj.model.params",
    "AssumedModesArm": "flexarm_mj.model.arm", "TipLine": "flexarm_mj.model.trajectory",
    "ReferenceMotion": "flexarm_mj.model.trajectory", "frozen_plant": "flexarm_mj.model.linearize",
    "stable_inversion": "flexarm_mj.model.inversion", "FlexibleNominal": "flexarm_mj.model.inversion",
    "InversionSettings": "flexarm_mj.model.inversion",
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
    "ClaimsSpec": "flexarm_mj.studies.claims", "load_claims_spec": "flexarm_mj.studies.claims",
    "claims_sweep": "flexarm_mj.studies.claims", "evaluate_candidate": "flexarm_mj.studies.claims",
    "render_result": "flexarm_mj.output.render", "certify_design": "flexarm_mj.analysis.certify",
    "reproduce": "flexarm_mj.apps.reproduce",
    # errors
    "FlexarmError": "flexarm_mj.errors", "ParameterError": "flexarm_mj.errors",
    "NumericalError": "flexarm_mj.errors", "SimulationDiverged": "flexarm_mj.errors",
    "RenderError": "flexarm_mj.errors",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API, defined=("__version__",))
