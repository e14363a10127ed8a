"""flexarm_mj: robust gain-scheduled H∞ control of a two-link flexible manipulator, with
MuJoCo as the high-fidelity evaluation plant.

The public API is importable from the package root (``from flexarm_mj import RunSpec,
simulate``); names load lazily (PEP 562), so importing the package, or running
``flexarm --help``, costs no scipy, python-control or MuJoCo import until a name that needs
them is used. The package is built in layers (:data:`LAYERS`, bottom up; each imports
only from itself and the layers before it, which a test checks): the foundations
(constants, environment, errors, worker processes, progress, the registry of names, the
protocols, the results store), ``model`` (parameters, beam, assumed-modes arm, reference,
linearization), ``robust`` (NCF synthesis, norms, LPV certificates), ``scheduling`` (the
paper's law and its rivals), ``design`` (the loop-shaping design on the arm),
``controllers`` and ``plants`` (what the loop drives), ``simulation`` (the loop, runs),
``output`` (plots, video), ``analysis``, ``studies`` (campaigns), ``bench`` (the benchmarks)
and ``apps`` (the command line, ``reproduce``).

Importing the package selects headless rendering (MUJOCO_GL=egl) unless the user chose a
backend, since mujoco reads the variable when it is first imported.
"""

import importlib.abc
import importlib.util
import os
import sys

from flexarm_mj._lazy import lazy_exports

os.environ.setdefault("MUJOCO_GL", "egl")

#: The package's layers, bottom up: the modules and sub-packages of ``flexarm_mj``, each
#: importing only from itself and the layers before it.
LAYERS = ("_lazy", "constants", "environ", "errors", "processes", "progress", "registry", "protocols", "storage",
          "model", "robust", "scheduling", "design", "controllers", "plants", "simulation", "output", "analysis",
          "studies", "bench", "apps")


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

#: module -> the public names it defines
_API = {
    # model
    "flexarm_mj.model.params": ("ArmParams", "LinkParams", "seed_params", "param_names", "load_params_file"),
    "flexarm_mj.model.arm": ("AssumedModesArm",),
    "flexarm_mj.model.trajectory": ("TipLine", "ReferenceMotion"),
    "flexarm_mj.model.linearize": ("frozen_plant",),
    "flexarm_mj.model.inversion": ("stable_inversion", "FlexibleNominal", "InversionSettings"),
    # robust
    "flexarm_mj.robust": ("ncf_synthesis", "gamma_min", "ncf_margin", "gap_metric", "nu_gap", "hinf_norm"),
    "flexarm_mj.robust.lpv": ("rate_certificate",),
    # design and scheduling
    "flexarm_mj.design": ("DesignSpec", "paper_spec", "ArmDesign"),
    "flexarm_mj.scheduling": ("SchedulingDomain", "PaperScheduler", "frozen_stability_report"),
    # controllers, plants, protocols
    "flexarm_mj.protocols": ("Controller", "Plant", "BaseController", "SENSOR_NAMES", "SENSOR_UNITS"),
    "flexarm_mj.controllers": ("ControllerContext", "ControllerBank", "FeedForward", "FeedbackController"),
    "flexarm_mj.plants": ("AnalyticPlant",),
    "flexarm_mj.plants.mujoco": ("MujocoPlant",),
    # registry
    "flexarm_mj.registry": (
        "ControllerSpec", "PlantSpec", "register_controller", "register_plant", "unregister", "parse_controller",
        "parse_plant", "controller_names", "plant_names"
    ),
    # simulation
    "flexarm_mj.simulation": ("RunSpec", "simulate", "run_loop", "LoopOptions", "LoopResult"),
    # studies, outputs, apps
    "flexarm_mj.studies": ("StudySpec", "load_spec", "sweep"),
    "flexarm_mj.studies.claims": ("ClaimsSpec", "load_claims_spec", "claims_sweep", "evaluate_candidate"),
    "flexarm_mj.output.render": ("render_result",),
    "flexarm_mj.analysis.certify": ("certify_design",),
    "flexarm_mj.apps.reproduce": ("reproduce",),
    # errors
    "flexarm_mj.errors": ("FlexarmError", "ParameterError", "NumericalError", "SimulationDiverged", "ProtocolError",
                          "RenderError", "StoreError", "ClusterError"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API, defined=("__version__",))
