"""Benchmark: NCF synthesis and the Fig. 3 + Fig. 4 curves (200 θ2 points), for the default
(robust) design and the paper's; best of 3. Target (issue 18): both curves in 1 s."""

import time

from flexarm_mj.bench._common import report, timeit
from flexarm_mj.design import ArmDesign, paper_spec
from flexarm_mj.progress import quiet  # noqa: E402, F401  (FLEXARM_QUIET silences the bars)
from flexarm_mj.robust import ncf_synthesis


def best(fn, repeat=3):
    b = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        b = min(b, time.perf_counter() - t0)
    return b


def main():
    rows, ratios = [], []
    for tag, d in (("robust", ArmDesign()), ("paper", ArmDesign(paper_spec()))):
        P, W1, W2 = d.plant(d.points[1]), d.W1, d.W2
        n = d.shaped(d.points[1]).nstates
        t_syn = timeit(lambda P=P, W1=W1, W2=W2: ncf_synthesis(P, W1=W1, W2=W2, factor=1.1), number=20)
        grid = d.theta2_grid(200)
        t_g = best(lambda d=d, grid=grid: d.gamma_min_curve(grid))
        t_d = best(lambda d=d, grid=grid: d.distance_curve(grid))
        t_s = best(lambda d=d, grid=grid: d.select_points(grid), repeat=1)
        rows += [(f"{tag}: one NCF synthesis, {n}-state shaped plant", t_syn * 1e3, "ms"),
                 (f"{tag}: γ_min curve, 200 points (Fig. 3)", t_g, "s"),
                 (f"{tag}: distance curve, 200 points (Fig. 4)", t_d, "s"),
                 (f"{tag}: design-point selection, 200 points", t_s, "s")]
        ratios.append((f"{tag}: (Fig. 3 + Fig. 4) / 1 s target", (t_g + t_d) / 1.0))
    report("design curves (target: Fig. 3 + Fig. 4 in 1 s)", rows, ratios)


if __name__ == "__main__":
    main()
