"""Regenerate the H2/O2 combustion table of :mod:`workbench.sim.combustion` (not imported).

Needs Cantera (not a dependency of the workbench): ``pip install --target /tmp/ct cantera`` then
``PYTHONPATH=/tmp/ct python -m workbench.sim._cantera_table``. Gaseous H2 and O2 at 298.15 K,
adiabatic constant-pressure equilibrium (``equilibrate("HP")``) at 30 bar with the GRI-Mech 3.0
H/O species. c* = sqrt(R T / W) / Gamma(gamma) with the frozen gamma of the equilibrium mixture.
"""

from __future__ import annotations

import math


def main() -> None:
    import cantera as ct

    gas = ct.Solution("h2o2.yaml")
    print("# MR    T_ad [K]   c* [m/s]   gamma   W [kg/kmol]")
    ratios = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 8.0, 9.0)
    for mr in ratios + (10.0, 12.0, 14.0, 16.0):
        n_h2, n_o2 = 1.0 / 2.016, mr / 31.998
        gas.TPX = 298.15, 30e5, {"H2": n_h2, "O2": n_o2}
        gas.equilibrate("HP")
        gamma = gas.cp_mass / gas.cv_mass
        big_gamma = math.sqrt(gamma) * (2 / (gamma + 1)) ** ((gamma + 1) / (2 * (gamma - 1)))
        c_star = math.sqrt(ct.gas_constant / gas.mean_molecular_weight * gas.T) / big_gamma
        print(f"{mr:5.1f} {gas.T:9.1f} {c_star:9.1f} {gamma:7.4f} {gas.mean_molecular_weight:9.3f}")


if __name__ == "__main__":
    main()
