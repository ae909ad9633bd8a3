"""The 21 classes from the rank conditions, and the classes each test eliminates."""

import numpy as np
import pytest

from solver.classes import (
    CLASSES,
    TYPES,
    class_of_matrix,
    classes_for,
    feasible_ranks,
    table_position,
    types_of_ranks,
)
from solver.svd import singular_values
from solver.tests_spec import (
    BASIC,
    PAPER_ORDER,
    class_test,
    default_schedule,
    parts,
    removes,
    spec,
)

# The table of docs/theory.md §3: for each row (R-part), the columns (I-part) marked Y.
TABLE = {
    1: {1},
    2: {2},
    3: {3, 4, 5, 6, 7},
    4: {3, 4, 7},
    5: {3, 5, 7},
    6: {3, 6, 7},
    7: {3, 4, 5, 6, 7},
}
TABLE_CELLS = {(row, col) for row, cols in TABLE.items() for col in cols}


def realise(N: int, n: int, ranks: tuple[int, int, int, int], rng) -> np.ndarray:
    """A random ``N x (N + n)`` matrix ``[out | in | pas]`` with the given ``(r, rI, rO, rP)``."""
    r, rI, rO, rP = ranks
    a, b, k = rI - rP, rO - rP, r - rP
    overlap = a + b - k
    basis = np.linalg.qr(rng.standard_normal((N, N)))[0]
    P, A = basis[:, :rP], basis[:, rP : rP + a]
    B = np.hstack([basis[:, rP : rP + overlap], basis[:, rP + a : rP + k]])

    def span(U, extra, cols):
        return U @ rng.standard_normal((U.shape[1], cols)) + extra @ rng.standard_normal(
            (extra.shape[1], cols)
        )

    out, inp = span(A, P, n), span(B, P, n)
    pas = P @ rng.standard_normal((rP, N - n))
    return np.hstack([out, inp, pas])


def columns(N: int, n: int):
    """Column indices of L_I, L_O, L_P in ``[out | in | pas]``."""
    out, inp, pas = np.arange(n), np.arange(n, 2 * n), np.arange(2 * n, N + n)
    return np.concatenate([out, pas]), np.concatenate([inp, pas]), pas


def matrix_ranks(L: np.ndarray, N: int, n: int) -> tuple[int, int, int, int]:
    """``(r, rI, rO, rP)`` of a matrix by numpy's rank."""
    cols_I, cols_O, cols_P = columns(N, n)
    rank = np.linalg.matrix_rank
    return rank(L), rank(L[:, cols_I]), rank(L[:, cols_O]), rank(L[:, cols_P])


def test_21_classes_in_the_table_positions():
    assert len(CLASSES) == 21
    assert {table_position(c) for c in CLASSES} == TABLE_CELLS
    assert list(CLASSES) == sorted(CLASSES, key=table_position)
    for c in CLASSES:
        assert list(c) == [t for t in TYPES if t in c]


@pytest.mark.parametrize("N,n", [(5, 3), (6, 3), (6, 4), (8, 3), (9, 5)])
def test_classes_are_the_same_for_large_enough_sizes(N, n):
    assert classes_for(N, n) == CLASSES


def test_small_sizes_give_subsets():
    assert len(classes_for(6, 2)) == 19
    assert len(classes_for(4, 1)) == 9
    for N, n in [(2, 1), (3, 2), (6, 2), (7, 6)]:
        assert set(classes_for(N, n)) < set(CLASSES)


@pytest.mark.parametrize("N,n", [(3, 1), (4, 2), (6, 2), (6, 3)])
def test_every_feasible_rank_tuple_is_realised(N, n):
    rng = np.random.default_rng(N * 10 + n)
    for ranks in feasible_ranks(N, n):
        assert matrix_ranks(realise(N, n, ranks, rng), N, n) == ranks


@pytest.mark.parametrize("N,n", [(3, 1), (3, 2), (4, 2)])
def test_random_sparse_matrices_have_only_feasible_ranks_and_reach_them_all(N, n):
    rng = np.random.default_rng(7)
    seen = set()
    for _ in range(20000):
        L = rng.integers(-1, 2, size=(N, N + n)) * (rng.random(N + n) > 0.4)
        seen.add(matrix_ranks(L.astype(float), N, n))
    assert seen == set(feasible_ranks(N, n))


def test_propositions_vii_and_viii_on_every_rank_tuple():
    N, n = 6, 3
    for r, rI, rO, rP in feasible_ranks(N, n):
        t = types_of_ranks(N, n, r, rI, rO, rP)
        assert (rO < N) == bool(t & {"RI", "RPM"}) == bool(t & {"IO", "IIM"})
        assert (rI < N) == bool(t & {"RO", "RPM"}) == bool(t & {"II", "IIM"})
        assert bool(t) == (rO < N or rI < N)


def test_class_of_matrix_reports_ranks_and_gap():
    rng = np.random.default_rng(3)
    N, n = 6, 3
    for ranks in feasible_ranks(N, n):
        L = realise(N, n, ranks, rng)
        cls, report = class_of_matrix(L, *columns(N, n))
        assert cls == tuple(t for t in TYPES if t in types_of_ranks(N, n, *ranks))
        r, rI, rO, rP = ranks
        assert report["ranks"] == {"L": r, "L_I": rI, "L_O": rO, "L_P": rP}
        assert report["gap"] > 1e6


def test_singular_values_match_lapack():
    """Matrices of every shape up to 8 x 8 with singular values spread over 14 decades, some
    exactly zero: the values agree with LAPACK's to a few units of rounding of the largest."""
    rng = np.random.default_rng(5)
    for _ in range(3000):
        m, k = rng.integers(1, 9, 2)
        r = min(m, k)
        U = np.linalg.qr(rng.standard_normal((m, m)))[0]
        V = np.linalg.qr(rng.standard_normal((k, k)))[0]
        values = 10.0 ** rng.uniform(-12, 2, r)
        values[rng.random(r) < 0.3] = 0.0
        S = np.zeros((m, k))
        S[range(r), range(r)] = np.sort(values)[::-1]
        M = U @ S @ V.T
        expected = np.linalg.svd(M, compute_uv=False)
        got = singular_values(M)
        assert got.shape == expected.shape
        assert np.all(np.abs(got - expected) <= 1e-14 * max(expected[0], 1e-300))
    assert singular_values(np.zeros((3, 5))).tolist() == [0.0, 0.0, 0.0]


def test_t7_empty_leaves_only_ro_ii():
    assert set(CLASSES) - removes("T7") == {("RO", "II")}
    assert set(CLASSES) - removes("T8") == {("RI", "IO")}


def test_t1_empty_removes_rows_4_to_7():
    assert removes("T1") == {c for c in CLASSES if table_position(c)[0] >= 4}
    assert removes("T2") == {c for c in CLASSES if table_position(c)[1] >= 4}


def test_t1_t2_empty_removes_rpm_iim_and_every_class_with_both():
    assert ("RPM", "IIM") in removes("T1+T2")
    assert removes("T1+T2") == {c for c in CLASSES if {"RPM", "IIM"} <= set(c)}


def test_row_and_column_tests():
    assert removes("T3") == {c for c in CLASSES if {"RI", "RPM"} <= set(c)}
    assert removes("T4") == {c for c in CLASSES if {"RO", "RPM"} <= set(c)}
    assert removes("T5") == {c for c in CLASSES if {"II", "IIM"} <= set(c)}
    assert removes("T6") == {c for c in CLASSES if {"IO", "IIM"} <= set(c)}
    assert removes("T3+T4") == {c for c in CLASSES if table_position(c)[0] == 7}


def test_class_specific_combinations_match_the_paper():
    assert class_test(("RO", "RPM", "II", "IIM")) == "T4+T5"
    assert class_test(("RI", "RO", "RPM", "II", "IO", "IIM")) == "T3+T4+T5+T6"
    assert class_test(("RI", "IO")) == "T7"
    assert class_test(("RI", "RO", "II", "IO")) == "T7+T8"
    for c in CLASSES:
        assert c in removes(class_test(c))


def test_default_schedule_is_the_paper_hierarchy_then_every_class_specific_test():
    schedule = default_schedule()
    assert schedule[: len(PAPER_ORDER)] == PAPER_ORDER
    eliminations = [removes(t) for t in schedule]
    assert len(set(eliminations)) == len(schedule)
    for c in CLASSES:
        assert removes(class_test(c)) in eliminations


def test_combined_specs_rename_xi_per_part():
    combined = spec("T3+T6")
    names = [k.name for k in combined.kernels]
    assert len(set(names)) == len(names) == 4
    assert {(o.a, o.b) for o in combined.orthogonal} == {
        ("xi_p_T3", "xi_O_T3"),
        ("xi_O_T6", "xi_L_T6"),
    }
    assert spec("T7").kernels == BASIC["T7"].kernels
    with pytest.raises(ValueError):
        parts("T9")
