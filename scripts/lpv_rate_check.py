"""Check a rate certificate against simulation of the scheduled loop as an LPV system
(flexarm_mj.analysis.certify.lpv_response): θ2 sweeps the range back and forth at each rate for 30 s.

    python scripts/lpv_rate_check.py [scheme] [rate ...]
"""

import sys

from flexarm_mj.analysis.certify import lpv_response
from flexarm_mj.design import DesignSpec


def main():
    scheme = sys.argv[1] if len(sys.argv) > 1 else "scheduled"
    rates = [float(r) for r in sys.argv[2:]] or [0.68, 7.8, 20.0, 50.0, 100.0]
    print(f"scheme {scheme} (default design): θ2 sweeps its range back and forth for 30 s")
    for r in lpv_response(DesignSpec(), scheme, rates):
        print(f"  |dθ2/dt| = {r['rate_rad_s']:7.2f} rad/s: max ‖x‖ = {r['max_norm']:.3g}, "
              f"‖x(30 s)‖ = {r['final_norm']:.3g}")


if __name__ == "__main__":
    main()
