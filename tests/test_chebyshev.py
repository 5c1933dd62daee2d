"""Barycentric interpolation on the Chebyshev–Lobatto grid (``footplan.dynamics.chebyshev``):
the rows of ``interpolation_matrix`` reproduce polynomials of the grid's degree, points on a
node (alone or among others) take that node's value exactly, and the scalar forms agree."""

from __future__ import annotations

import numpy as np
from numpy.polynomial import chebyshev as cheb

from footplan.dynamics.chebyshev import (
    barycentric,
    barycentric4,
    chebyshev_grid,
    interpolation_matrix,
)


def test_rows_reproduce_polynomials() -> None:
    grid = chebyshev_grid(16)
    rng = np.random.default_rng(3)
    coef = rng.normal(size=17)
    values = cheb.chebval(2.0 * grid.nodes - 1.0, coef)
    u = np.concatenate((rng.uniform(0.0, 1.0, 40), [0.0, 1.0, 1e-9, 1.0 - 1e-12]))
    mat = interpolation_matrix(grid, u)
    np.testing.assert_allclose(mat @ values, cheb.chebval(2.0 * u - 1.0, coef), atol=1e-12)
    np.testing.assert_allclose(mat.sum(axis=1), 1.0, atol=1e-14)


def test_points_on_nodes_take_the_node_values() -> None:
    grid = chebyshev_grid(12)
    for u in ([grid.nodes[4]], [0.3, grid.nodes[0], 0.7, grid.nodes[12]], [0.25, 0.5]):
        mat = interpolation_matrix(grid, np.array(u))
        for row, point in zip(mat, u, strict=True):
            hit = np.flatnonzero(grid.nodes == point)
            if hit.size:
                np.testing.assert_array_equal(row, np.eye(13)[hit[0]])
            else:
                assert np.all(np.isfinite(row)) and abs(row.sum() - 1.0) < 1e-14


def test_scalar_forms_agree_with_the_matrix() -> None:
    grid = chebyshev_grid(16)
    nodes, weights = grid.nodes.tolist(), grid.weights.tolist()
    values = np.cos(3.0 * grid.nodes)
    rows = [tuple(v) for v in np.column_stack((values, 2 * values, -values, values**2))]
    for u in (0.0, 0.123, grid.nodes[5], 0.999, 1.0):
        row = interpolation_matrix(grid, np.array([u]))[0]
        expected = row @ np.column_stack((values, 2 * values, -values, values**2))
        assert abs(barycentric(nodes, weights, u, values.tolist()) - expected[0]) < 1e-14
        np.testing.assert_allclose(barycentric4(nodes, weights, u, rows), expected, atol=1e-14)
