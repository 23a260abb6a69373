"""Property-based checks (hypothesis) of small pure functions."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nonholo_pin.model.chained import CarXAligned, Heading, XAligned, wrap_angle
from nonholo_pin.model.constraints import independent_rows

finite = st.floats(min_value=-50, max_value=50, allow_nan=False)


@given(finite)
def test_wrap_angle_is_the_same_angle_in_range(a):
    w = wrap_angle(a)
    assert -np.pi <= w < np.pi
    assert abs(np.sin(w) - np.sin(a)) < 1e-9 and abs(np.cos(w) - np.cos(a)) < 1e-9


@settings(max_examples=200)
@given(finite, finite, st.floats(-1.3, 1.3), st.floats(-0.9, 0.9), finite, finite)
def test_transforms_invert(x, y, th, phi, u1, u2):
    for tr, s in ((XAligned(), np.array([x, y, th])), (Heading(), np.array([x, y, th])),
                  (CarXAligned(0.5), np.array([x, y, th, phi]))):
        assert np.allclose(tr.state_from_x(tr.psi(s)), s, atol=1e-9)
        u = np.array([u1, u2])
        assert np.allclose(tr.u_from_nu(s, tr.nu_from_u(s, u)), u, rtol=1e-9, atol=1e-9)


@given(st.integers(1, 6), st.integers(0, 4), st.integers(0, 2**31 - 1))
def test_independent_rows_keep_the_rank(n_indep, n_dep, seed):
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(n_indep, 8))
    dep = rng.normal(size=(n_dep, n_indep)) @ base
    J = np.vstack((base, dep))[rng.permutation(n_indep + n_dep)]
    kept = independent_rows(J)
    assert len(kept) == np.linalg.matrix_rank(J) == n_indep
    assert kept == sorted(kept)
