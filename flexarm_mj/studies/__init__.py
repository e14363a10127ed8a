"""Model-mismatch robustness studies: a spec, a resumable parallel runner (Dask), tables
and plots."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.studies.spec": ("DIMENSIONS", "Dimension", "StudySpec", "load_spec"),
    "flexarm_mj.studies.runner": ("Job", "expand_jobs", "run_job", "sweep"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
