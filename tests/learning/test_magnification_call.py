"""learning.magnification: the per-seed loop and its statistics as one library call."""
import math

import numpy as np
import pytest

from fixedpoint_som.learning import (Lattice, Neighbourhood, NoMagnificationExponent, Schedule, TooFewUnits,
                                     kohonen, magnification, magnification_1d, magnification_3d, make_density)
from fixedpoint_som.robot import Workspace
from fixedpoint_som.table import lattice_centres

WS = Workspace()


def test_1d_is_magnification_1d_over_the_seeds():
    row = magnification(1, [0, 1], n=20, steps=20_000)
    ref = magnification_1d(n=20, steps=20_000, seeds=(0, 1))
    assert row == {"dim": 1, "n": 20, "steps": 20_000, "seeds": 2, "density": "1+3x", "alpha": ref["alpha"],
                   "alpha_se": ref["alpha_se"], "theory": 2 / 3}
    assert row["alpha_se"] > 0


def test_3d_mean_and_standard_error_over_seeds():
    dens = make_density(WS, "hotspot", sigma=0.05)
    row = magnification(3, (0, 1), n=5, steps=4000, ws=WS, density=dens, bins=3)
    # the reference: one plain Kohonen map per seed, as the command did it
    alphas = []
    for s in (0, 1):
        rng = np.random.default_rng([s, 9])
        lat = Lattice((5, 5, 5))
        nb = Neighbourhood("gaussian", Schedule("exponential", 1.25, 0.5, steps=4000))
        w = kohonen(lambda m: dens.sample(rng, m), lat, 4000, Schedule("exponential", 0.5, 0.005, steps=4000),
                    nb, lattice_centres(WS, lat.shape), WS.origin, [WS.edge] * 3)
        alphas.append(magnification_3d(w, WS, dens, 3)["alpha"])
    a = np.array(alphas)
    assert row["alpha"] == float(a.mean())
    assert row["alpha_se"] == float(a.std(ddof=1) / math.sqrt(2))
    assert (row["dim"], row["n"], row["steps"], row["seeds"], row["density"], row["bins"]) == (3, 5, 4000, 2,
                                                                                                "hotspot", 3)


def test_3d_refusals_carry_the_facts():
    with pytest.raises(NoMagnificationExponent) as e:
        magnification(3, (0,), ws=WS, density=make_density(WS, "uniform"))
    assert e.value.density == "uniform"
    with pytest.raises(TooFewUnits) as e:
        magnification(3, (0,), n=1, ws=WS, density=make_density(WS, "hotspot"))
    assert (e.value.n, e.value.minimum) == (1, 2)


def test_3d_takes_a_lattice_shape_as_every_command():
    """-n is a lattice shape everywhere: (n1, n2, n3), "n1xn2xn3" and n are one lattice; n is the cube n^3."""
    dens = make_density(WS, "hotspot", sigma=0.05)
    row = magnification(3, (0,), n=(4, 4, 5), steps=2000, ws=WS, density=dens, bins=3)
    assert row["n"] == "4x4x5"
    assert magnification(3, (0,), n="4x4x5", steps=2000, ws=WS, density=dens, bins=3) == row
    rng = np.random.default_rng([0, 9])
    lat = Lattice((4, 4, 5))
    nb = Neighbourhood("gaussian", Schedule("exponential", 1.25, 0.5, steps=2000))
    w = kohonen(lambda m: dens.sample(rng, m), lat, 2000, Schedule("exponential", 0.5, 0.005, steps=2000),
                nb, lattice_centres(WS, lat.shape), WS.origin, [WS.edge] * 3)
    assert row["alpha"] == magnification_3d(w, WS, dens, 3)["alpha"]
    assert magnification(3, (0,), n=(3, 3, 3), steps=2000, ws=WS, density=dens, bins=3)["n"] == 3
    with pytest.raises(ValueError, match="number of units"):
        magnification(1, (0,), n=(20, 1, 1))
