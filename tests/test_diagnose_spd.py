"""ipb_sim.diagnose.spd: sparse SPD solves without pivoting."""
import numpy as np
import pytest
from scipy import sparse

from ipb_sim.diagnose.spd import factor_spd, solve_spd


def arrowhead(n_blocks, n_global, seed):
    """J^T J of a multiple-shooting-like Jacobian: 4x4 state blocks chained, global columns dense."""
    rng = np.random.default_rng(seed)
    rows, n = [], 4 * n_blocks + n_global
    for k in range(n_blocks):  # each segment's residuals see its own states, its neighbour's and the globals
        block = np.zeros((8, n))
        block[:, n_global + 4 * k:n_global + 4 * k + 4] = rng.normal(size=(8, 4))
        if k + 1 < n_blocks:
            block[:4, n_global + 4 * k + 4:n_global + 4 * k + 8] = rng.normal(size=(4, 4))
        block[:, :n_global] = rng.normal(size=(8, n_global))
        rows.append(block)
    J = sparse.csr_matrix(np.vstack(rows))
    return (J.T @ J).tocsc()


@pytest.mark.parametrize("n_blocks, n_global", [(1, 0), (10, 3), (200, 6)])
def test_solution_matches_the_dense_solve(n_blocks, n_global):
    H = arrowhead(n_blocks, n_global, seed=n_blocks)
    b = np.random.default_rng(1).normal(size=H.shape[0])
    np.testing.assert_allclose(solve_spd(H, b), np.linalg.solve(H.toarray(), b), rtol=1e-8, atol=1e-10)


def test_fill_stays_near_the_matrix_not_dense():
    H = arrowhead(300, 6, seed=3)
    lu = factor_spd(H)
    # the dense columns ordered last: the factors hold a few times the matrix, not n^2/2
    assert lu.L.nnz + lu.U.nnz < 3 * H.nnz < H.shape[0] ** 2 / 4


def test_closed_form_diagonal():
    H = sparse.diags([2.0, 4.0, 8.0], format="csc")
    np.testing.assert_allclose(solve_spd(H, [2.0, 2.0, 2.0]), [1.0, 0.5, 0.25])


def test_singular_matrix_raises_linalgerror():
    H = sparse.csc_matrix(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(np.linalg.LinAlgError):
        solve_spd(H, [1.0, 2.0])
