"""Studies: spec validation, Dask vs serial equality (kill and resume: test_store.py)."""

import os
import sys
import textwrap

import numpy as np
import pytest

from flexarm_mj.registry import unregister
from flexarm_mj.studies import StudySpec, expand_runs, load_spec, sweep

#: The user's setting, read as the module is collected (before any cluster of this process).
USER_MALLOC_TRIM = os.environ.get("MALLOC_TRIM_THRESHOLD_")

SMALL = {"name": "small", "plants": ["model8"], "controllers": ["ff", "naive"],
         "design": {"weight": "robust"}, "dimensions": {"payload_mass": {"grid": [0.0, 0.2]},
                                                      "duration": {"grid": [0.5]}}}


def test_shipped_specs_load():
    for name in ("higher_modes", "higher_modes_paper", "payload_stiffness", "motion"):
        spec = load_spec(f"scripts/studies/{name}.toml")
        assert expand_runs(spec)


@pytest.mark.parametrize("change,needle", [
    ({"dimensions": {"payload": {"grid": [1.0]}}}, "dimensions.payload: unknown parameter"),
    ({"dimensions": {"payload_mass": {"dist": "uniform", "low": 0.5, "high": 0.1}}, "samples": 3},
     "negative range"),
    ({"dimensions": {"damping_ratio": {"grid": [-0.1]}}}, r"outside the allowed range \[0, 1\) \(damping ratio"),
    ({"plants": ["robot"]}, "plants: unknown plant"),
    ({"colour": "red"}, "unknown field"),
    ({"dimensions": {"control_rate_hz": {"grid": [300.0]}}}, "not an integer divisor"),
])
def test_bad_specs_rejected_with_field_named(change, needle):
    with pytest.raises(ValueError, match=needle):
        StudySpec.from_dict({**SMALL, **change})


def test_missing_name_rejected():
    with pytest.raises(ValueError, match="name: missing"):
        StudySpec.from_dict({k: v for k, v in SMALL.items() if k != "name"})


def test_perturbations_apply_once_to_the_nominal_plant_never_the_design():
    from flexarm_mj.model.params import seed_params
    from flexarm_mj.simulation.runs import RunSpec
    from flexarm_mj.studies.parameters import apply_all

    base = RunSpec(controller="ff", plant_params=seed_params())
    run = apply_all(base, {"EI1_pct": 20.0, "payload_mass": 0.5})
    p = run.plant_params
    assert p.link1.EI == pytest.approx(1.4 * 1.2) and p.payload_mass == 0.5 and run.design == base.design
    assert apply_all(base, {"EI1_pct": 20.0}).plant_params.link1.EI == pytest.approx(1.68)  # not compounding
    assert apply_all(base, {"link1.EI": 2.0}).plant_params.link1.EI == 2.0  # a field by its own name
    assert apply_all(base, {}) == base
    spec = StudySpec.from_dict({**SMALL, "dimensions": {"payload_mass": {"grid": [0.1, 0.2]}}})
    assert [r.run.plant_params.payload_mass for r in expand_runs(spec)] == [0.1, 0.1, 0.2, 0.2]  # ff, naive
    with pytest.raises(ValueError, match="more than one dimension changes link1.EI"):
        StudySpec.from_dict({**SMALL, "dimensions": {"EI1_pct": {"grid": [10.0]}, "link1.EI": {"grid": [2.0]}}})


def _stable_part(rows):
    return [{k: v for k, v in r.items() if k not in ("wall_s",)} for r in rows]


@pytest.mark.long
@pytest.mark.xdist_group("local-cluster")  # with the next test: one worker starts the forkserver once
def test_local_cluster_equals_serial(tmp_path, monkeypatch):
    """The package's own LocalCluster (worker processes, their preload and BLAS pinning)
    against serial runs. The runs need no design (a plugin's zero-torque controller), so the
    workers' start is what this measures; the controller notes what its worker had imported
    before the run: the preload must have brought in the design stack and MuJoCo (found by
    the sweep benchmark: with DesignSpec out of the design module, the preload stopped
    importing python-control, and the first sweep on a started cluster paid for it)."""
    (tmp_path / "preload_probe.py").write_text(textwrap.dedent(f'''
        import os, sys
        import numpy as np
        from flexarm_mj import BaseController, register_controller

        class Probe(BaseController):
            def __init__(self, ctx):
                super().__init__(ctx.control_dt)
                loaded = " ".join(m for m in ("control", "slycot", "mujoco") if m in sys.modules)
                with open(os.path.join({str(tmp_path)!r}, f"loaded-{{os.getpid()}}"), "w") as f:
                    f.write(loaded)

            def __call__(self, t, sensors):
                return np.zeros(2)

        register_controller("probe", Probe)
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    spec = StudySpec.from_dict({**SMALL, "controllers": ["probe"], "plugins": ["preload_probe"]})
    try:
        serial = sweep(spec, tmp_path / "serial", workers=1, progress=False, figures=False)
        dask = sweep(spec, tmp_path / "dask", workers=2, progress=False, figures=False)
    finally:  # the serial sweep registered it in this process; leave the registry as it was
        unregister("probe")
    assert _stable_part(serial) == _stable_part(dask)
    assert (tmp_path / "dask" / "summary.csv").exists() and (tmp_path / "dask" / "runs.csv").exists()
    workers = [p for p in tmp_path.glob("loaded-*") if p.name != f"loaded-{os.getpid()}"]
    assert workers and all(p.read_text() == "control slycot mujoco" for p in workers), \
        {p.name: p.read_text() for p in workers}


@pytest.mark.xdist_group("local-cluster")
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the package forks its Dask workers on Linux only")
def test_a_later_local_cluster_is_forked_from_the_started_server_with_this_process_environment(monkeypatch):
    """The package's LocalCluster forks its workers from one server process started with the
    first cluster. A forked worker starts with the server's environment as it was then: a
    variable set since, and the BLAS threads asked for now, must still reach it."""
    from dask.distributed import Client

    from flexarm_mj.processes import local_cluster

    def facts():
        import os

        from threadpoolctl import threadpool_info

        blas = [d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"]
        return os.getppid(), os.environ.get("FLEXARM_PROBE"), blas, os.environ.get("MALLOC_TRIM_THRESHOLD_")

    monkeypatch.setenv("FLEXARM_BLAS_THREADS", "2")
    local_cluster(1).close()  # the server starts here (or started with an earlier cluster)
    monkeypatch.delenv("FLEXARM_BLAS_THREADS")
    monkeypatch.setenv("FLEXARM_PROBE", "set after the server started")
    cluster = local_cluster(1)
    try:
        with Client(cluster) as client:
            ((parent, probe, blas, trim),) = client.run(facts).values()
    finally:
        cluster.close()
    assert parent != os.getpid()  # forked by the server, not spawned by this process's nanny
    assert probe == "set after the server started" and blas and set(blas) == {1}  # numpy's, scipy's, ...
    # Dask's default for its workers, MALLOC_TRIM_THRESHOLD_=65536, makes glibc unmap every freed
    # large array and map it again: the 4 s move's 2-mode inverse takes 0.85 s instead of 0.51 s
    # with it. The workers keep what the user's environment has (unset: glibc's adaptive default).
    assert trim == USER_MALLOC_TRIM


@pytest.mark.xdist_group("local-cluster")
def test_a_local_cluster_leaves_this_process_environment_as_it_was(monkeypatch):
    """Dask's nanny sets its workers' variables (MALLOC_TRIM_THRESHOLD_, PYTHONHASHSEED,
    __DASK_PARENT_PID) in the environment of the process that starts the cluster and leaves
    them there, so every process started from it later inherited them: found by the limits
    benchmark, whose test-suite run after its sweeps took 55 s instead of 51 s."""
    from flexarm_mj.processes import local_cluster

    for name in ("MALLOC_TRIM_THRESHOLD_", "PYTHONHASHSEED", "__DASK_PARENT_PID"):
        monkeypatch.delenv(name, raising=False)  # left by an earlier cluster of this process, if any
    before = dict(os.environ)
    local_cluster(1).close()
    assert dict(os.environ) == before


def test_failing_run_recorded_not_fatal(tmp_path):
    spec = StudySpec.from_dict({**SMALL, "dimensions": {"duration": {"grid": [0.5]},
                                                        "EI1_pct": {"grid": [-90.0]}}})
    rows = sweep(spec, tmp_path, workers=1, progress=False, figures=False)
    assert len(rows) == 2 and all(r["status"] in ("diverged", "error") for r in rows)
    assert all(r.get("reason") or r.get("exception") for r in rows)


def test_the_worker_preload_loads_each_kernel_with_the_types_a_run_passes(monkeypatch):
    """The preload calls each compiled kernel once so that numba loads its cached code in the
    forkserver (0.3 s less in every forked worker's first run): with the argument types runs
    pass, or a run would compile or load a second version of the kernel itself. Recorded by
    wrapping the kernels: the types of every call a scheduled run with the flexible
    feed-forward and one with the rigid one make must be among the preload's."""
    import numba

    from flexarm_mj.controllers import runtime
    from flexarm_mj.controllers.builtin import controller_bank
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.model import inversion, kernels, trajectory
    from flexarm_mj.model.inversion import clear_inverse_cache
    from flexarm_mj.scheduling import _kernel
    from flexarm_mj.simulation import RunSpec, simulate
    from flexarm_mj.studies.preload import load_compiled_kernels

    seen: dict[str, set] = {}
    calls: dict[str, int] = {}

    def record(module, name):
        kernel = getattr(module, name)

        def call(*args):
            calls[name] = calls.get(name, 0) + 1
            if calls[name] <= 20:  # a run's every tick passes the types of its first (typeof costs µs)
                seen.setdefault(name, set()).add(tuple(numba.typeof(a) for a in args))
            return kernel(*args)

        monkeypatch.setattr(module, name, call)

    # the kernels called from Python only: one that another kernel calls (structure_functions,
    # forward_dynamics, ...) is loaded with its caller, and must stay unwrapped for it to compile
    for module, names in ((runtime, ["_table_tick"]), (inversion, ["_nominal_rows"]), (_kernel, ["law_core", "interpolate"]),
                          (trajectory, ["_reference_kernel", "_tip_kernel", "_profile_kernel", "_path_theta1"]),
                          (kernels, ["rk4", "sensor_vector", "state_check", "inverse_dynamics", "force_jacobians",
                                     "frozen_state_matrices", "tip_jacobian", "mass_matrix"])):
        for name in names:
            record(module, name)
    load_compiled_kernels()
    preloaded = {k: set(v) for k, v in seen.items()}
    seen.clear()
    calls.clear()
    clear_inverse_cache()  # the run computes its inverse here, not in an earlier test of this process
    assert simulate(RunSpec(plant="model8", controller="scheduled", feedforward="flexible", settle=0.0)).stable
    assert simulate(RunSpec(plant="model8", controller="scheduled", settle=0.0)).stable
    design = controller_bank(DesignSpec()).design  # what building a design asks of the arm (cached here)
    design.shaped_matrices(design.domain.lo)
    controller_bank(DesignSpec()).scheduler("scheduled").gains(design.domain.lo)  # the paper's law (a gain table)
    design.arm.mass_matrix(np.zeros(design.arm.nq))
    assert seen.keys() <= preloaded.keys()
    for name, types in seen.items():
        assert types <= preloaded[name], (name, types - preloaded[name])
