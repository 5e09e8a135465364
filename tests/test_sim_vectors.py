"""The level-1 model's fast paths give numpy's numbers."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from flightlog.sim import rotor
from flightlog.sim.vectors import cross


@pytest.mark.parametrize("shapes", [((3,), (3,)), ((5, 3), (3,)), ((3,), (2, 4, 3)),
                                    ((2, 1, 3), (4, 3))])
def test_cross_is_numpys_cross(shapes):
    rng = np.random.default_rng(0)
    a, b = (rng.standard_normal(shape) for shape in shapes)
    assert_array_equal(cross(a, b), np.cross(a, b))


def test_cross_takes_sequences():
    assert_array_equal(cross((1.0, 0.0, 0.0), [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0])


def test_the_azimuth_mean_is_numpys_mean():
    values = np.random.default_rng(1).standard_normal((7, rotor._AZIMUTHS))
    np.testing.assert_allclose(rotor._azimuth_mean(values), values.mean(-1), rtol=1e-15)
