"""Model-mismatch robustness studies: a spec, a resumable parallel runner (Dask), tables
and plots."""

from flexarm_mj.studies.runner import Job, expand_jobs, run_job, sweep
from flexarm_mj.studies.spec import DIMENSIONS, Dimension, StudySpec, load_spec

__all__ = ["DIMENSIONS", "Dimension", "StudySpec", "load_spec", "Job", "expand_jobs", "run_job", "sweep"]
