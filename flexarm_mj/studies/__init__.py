"""Model-mismatch robustness studies as campaigns: a spec whose dimensions vary named
parameters, expanded into RunSpecs and run on the one resumable executor; tables and plots."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.studies.parameters": ("PARAMETERS", "Parameter"),
    "flexarm_mj.studies.spec": ("Dimension", "StudySpec", "load_spec"),
    "flexarm_mj.studies.runner": ("StudyRun", "expand_runs", "run_study_run", "sweep"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
