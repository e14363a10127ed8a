"""Model-mismatch robustness studies: a spec, a resumable parallel runner (Dask), tables
and plots."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "DIMENSIONS": "flexarm_mj.studies.spec", "Dimension": "flexarm_mj.studies.spec",
    "StudySpec": "flexarm_mj.studies.spec", "load_spec": "flexarm_mj.studies.spec",
    "Job": "flexarm_mj.studies.runner", "expand_jobs": "flexarm_mj.studies.runner",
    "run_job": "flexarm_mj.studies.runner", "sweep": "flexarm_mj.studies.runner",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
