#!/usr/bin/python3
"""The continuum benchmark's case solved with SciPy (Debian's python3-scipy), for comparison.

The baseline mixture (phibar_s = 0.5, t_end = 10 s, MISSION.md section 6) with the same
semi-discretisation as engine/continuum/segregation_model.cpp: conservative finite volumes,
phase-upwind segregation flux with MUSCL/minmod face values, central diffusion, zero flux at
both ends; integrated by solve_ivp's BDF method (variable order) with a banded Jacobian
sparsity, so SciPy gets every advantage the C++ solver has except the language. The error is
the relative error of the small grains' centre of mass on 3 mm bins at t_end against the
reference COM given on the command line (segscale's 3200-cell, rtol 1e-11 solution, printed
by continuum_bench).

    continuum_scipy.py REFERENCE_COM_M   -> lines "cells rtol wall_s rel_com_error"
"""
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.sparse import diags

DS, DL, H = 1.5e-3, 3.0e-3, 0.075
A1, B1, C = 7.75, 0.19, 0.108
U0, LAM = 9.49e-6, 6.09e-3
P0, PHI_S, RHO, G = 1600.0, 0.6, 2500.0, 9.81
PHIBAR, T_END = 0.5, 10.0


def make_rhs(n):
    h = H / n
    zf = np.arange(1, n) * h  # interior faces
    gdot = U0 / LAM * np.exp(zf / LAM)
    p = P0 + PHI_S * RHO * G * (H - zf)
    coef = A1 * (DL / DS - 1) ** B1 * RHO * G * gdot / p

    def rhs(_t, phi):
        d = np.diff(phi)
        slope = np.zeros(n)
        a, b = d[:-1], d[1:]
        slope[1:-1] = np.where(a * b <= 0, 0.0, np.where(np.abs(a) < np.abs(b), a, b))
        below = phi[:-1] + 0.5 * slope[:-1]
        above = phi[1:] - 0.5 * slope[1:]
        pf = 0.5 * (phi[:-1] + phi[1:])
        dbar = pf * DS + (1 - pf) * DL
        flux = (-coef * dbar**2 * np.clip(above, 0, 1) * np.clip(1 - below, 0, 1)
                - C * gdot * dbar**2 * d / h)
        out = np.zeros(n)
        out[:-1] -= flux / h
        out[1:] += flux / h
        return out

    return rhs


def com_small_binned(phi, n, bin_m=3e-3):
    nb = int(round(H / bin_m))
    # Cells nest in bins for the grids used here (multiples of 25 cells).
    b = phi.reshape(nb, n // nb).mean(axis=1)
    z = (np.arange(nb) + 0.5) * (H / nb)
    return float((z * b).sum() / b.sum())


def main():
    ref = float(sys.argv[1])
    print("# SciPy %s solve_ivp BDF, banded jac_sparsity; reference COM %.9g m" %
          (__import__("scipy").__version__, ref))
    print("%-6s %-8s %-10s %s" % ("cells", "rtol", "wall_s", "rel_com_error"))
    for rtol in (1e-4, 1e-6, 1e-8):
        for n in (25, 50, 100, 200, 400, 800, 1600):
            sparsity = diags([1] * 5, [-2, -1, 0, 1, 2], shape=(n, n))
            best, com = float("inf"), float("nan")
            for _ in range(3):  # best of three, as continuum_bench does
                t0 = time.perf_counter()
                sol = solve_ivp(make_rhs(n), (0, T_END), np.full(n, PHIBAR), method="BDF",
                                rtol=rtol, atol=rtol * 1e-4, jac_sparsity=sparsity,
                                t_eval=[T_END])
                best = min(best, time.perf_counter() - t0)
                if not sol.success:
                    print("# n=%d rtol=%g failed: %s" % (n, rtol, sol.message))
                    break
                com = com_small_binned(sol.y[:, -1], n)
            print("%-6d %-8.0e %-10.4f %.3e" % (n, rtol, best, abs(com - ref) / ref), flush=True)


if __name__ == "__main__":
    main()
