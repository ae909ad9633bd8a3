"""Per-box classification on the paper's planar manipulator: certificates, Newton, schedule."""

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from solver.certificates import box_margins, weyl_margin
from solver.classes import CLASSES
from solver.classify import Classifier
from solver.model import (
    Kernel,
    SystemSpec,
    build_system,
    compile_mechanism,
    lift,
    load_mechanism,
)
from solver.paver import Paver
from solver.tests_spec import class_test, removes, spec
from solver.witness import (
    BOX_TOL,
    box_starts,
    clear_ranks,
    find_point,
    gauss_newton,
    orient,
    project,
    start_point,
    witness,
)

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "planar_2dof.json"
ANGLES = ("tA", "tE", "tB", "tC", "tD", "tG")
SIGMA = 0.05


@pytest.fixture(scope="module")
def model():
    return compile_mechanism(load_mechanism(EXAMPLE))


@pytest.fixture(scope="module")
def classifier(model):
    return Classifier(model, SIGMA)


def coordinates(x: float, y: float, **angles: float) -> np.ndarray:
    """Model coordinates q of the planar example from x, y and the six angles."""
    q = [x, y]
    for name in ANGLES:
        q += [np.cos(angles[name]), np.sin(angles[name])]
    return np.array(q)


def random_q(rng) -> np.ndarray:
    """A random point of the coordinate box (not on the configuration space)."""
    return coordinates(
        *rng.uniform(-3, 3, 2), **dict(zip(ANGLES, rng.uniform(-np.pi, np.pi, 6), strict=True))
    )


@pytest.fixture(scope="module")
def singular_points(model, classifier):
    """Singular configurations found by Newton on T7 and T8 from random starts, by class."""
    rng = np.random.default_rng(11)
    found: dict[tuple, list[np.ndarray]] = {}
    for test in ("T7", "T8"):
        system = classifier.system(test)
        for _ in range(30):
            start = project(classifier.config, random_q(rng))
            x = find_point(model, system, spec(test), system.initial_box, [start])
            if x is not None:
                q = x[: model.n_q]
                found.setdefault(witness(model, q)[0], []).append(q)
    return found


def forward_points(model, singular_points) -> list[np.ndarray]:
    """The (RO, II) points found, farthest from an L_O singularity first (by the smallest
    singular value of L_O): in a small box around the first ones only L_I is singular."""
    return sorted(singular_points[("RO", "II")], key=lambda q: -np.linalg.svd(
        model.submatrix("L_O", model.L_at(q)), compute_uv=False)[-1])


def around(q: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The box of half-width h around q."""
    return q - h, q + h


def test_weyl_margin_is_a_lower_bound_of_the_smallest_singular_value():
    rng = np.random.default_rng(0)
    M0 = rng.standard_normal((4, 4))
    lo, hi = M0 - 0.01, M0 + 0.02
    bound = weyl_margin(M0, lo, hi, "right")
    for _ in range(200):
        M = lo + rng.random((4, 4)) * (hi - lo)
        assert np.linalg.svd(M, compute_uv=False)[-1] >= bound
    assert weyl_margin(np.zeros((4, 6)), np.zeros((4, 6)), np.zeros((4, 6)), "right") == -np.inf
    assert weyl_margin(M0, lo, np.full((4, 4), np.inf), "right") == -np.inf
    assert weyl_margin(np.zeros((3, 0)), np.zeros((3, 0)), np.zeros((3, 0)), "right") == np.inf


def test_weyl_proves_L_I_nonsingular_near_a_regular_configuration(model, classifier):
    q = project(
        classifier.config, coordinates(-1.0, 2.0, tA=1.0, tE=2.0, tB=0.5, tC=0.3, tD=2.0, tG=0.2)
    )
    assert np.max(np.abs(model.phi_at(q))) < 1e-9
    assert witness(model, q)[0] == ()
    margins = box_margins(model, *around(q, 0.005))
    assert margins[("L_I", "right")] > 0
    assert margins[("L_O", "right")] > 0


def test_weyl_cannot_certify_around_a_forward_singular_configuration(model, singular_points):
    q = forward_points(model, singular_points)[0]
    margins = box_margins(model, *around(q, 0.005))
    assert margins[("L_I", "right")] <= 0
    assert margins[("L_O", "right")] > 0


def test_newton_shows_t8_non_empty_around_a_forward_singularity(classifier, singular_points):
    q = forward_points(classifier.model, singular_points)[0]
    q_lo, q_hi = around(q, 0.01)
    outcome = classifier.run_test("T8", classifier.region(q_lo, q_hi))
    assert (outcome.result, outcome.method) == ("NE", "newton")
    assert np.all(outcome.x[: len(q)] >= q_lo - 1e-9)
    assert np.all(outcome.x[: len(q)] <= q_hi + 1e-9)


def test_box_around_a_ro_ii_configuration_is_fully_classified(classifier, singular_points):
    q = forward_points(classifier.model, singular_points)[1]
    result = classifier.classify(*around(q, 0.01))
    assert result.candidates == [("RO", "II")]
    assert result.confirmed == [("RO", "II")]
    assert result.tests["T7"] == "E" and result.tests["T8"] == "NE"
    (record,) = result.witnesses
    assert record["class"] == ["RO", "II"] and record["gap"] > 1e3
    assert set(record["singular_values"]) == {"L", "L_I", "L_O", "L_P"}


def folded_four_bar() -> np.ndarray:
    """tD = pi (C on A), tA = pi, y = 0: G = (-3.5, 0); F closes the five-bar (FG = 2, EF = 3)."""
    G, E = np.array([-3.5, 0.0]), np.array([1.0, 0.0])
    d = np.linalg.norm(E - G)
    a = (d**2 + 2.0**2 - 3.0**2) / (2 * d)
    F = G + np.array([a, np.sqrt(4.0 - a**2)])
    tG, tE = np.arctan2(*(F - G)[::-1]), np.arctan2(*(F - E)[::-1])
    return coordinates(*G, tA=np.pi, tE=tE, tB=0.0, tC=np.pi, tD=np.pi, tG=tG)


def test_folded_four_bar_keeps_its_class(model, classifier):
    q = folded_four_bar()
    assert np.max(np.abs(model.phi_at(q))) < 1e-12
    assert witness(model, q)[0] == ("RI", "RPM", "IO", "IIM")
    result = classifier.classify(*around(q, 0.01))
    assert ("RI", "RPM", "IO", "IIM") in result.candidates
    assert ("RI", "RPM", "IO", "IIM") in result.confirmed
    assert result.tests["T1"] == "NE" and result.tests["T2"] == "NE"
    assert result.stats["witness_conflicts"] == 0


def test_every_found_singularity_keeps_its_class_and_witnesses_are_candidates(
    model, classifier, singular_points
):
    assert {("RO", "II"), ("RI", "IO")} <= singular_points.keys()
    for cls, points in singular_points.items():
        for q in points[:3]:
            result = classifier.classify(*around(q, 0.02))
            assert cls in result.candidates
            assert set(result.confirmed) <= set(result.candidates)
            assert result.stats["witness_conflicts"] == 0
            for record in result.witnesses:
                assert tuple(record["class"]) in result.confirmed
                assert record["residual"] < 1e-9


def test_a_box_without_singularities_has_no_candidates(classifier):
    q = project(
        classifier.config, coordinates(-1.0, 2.0, tA=1.0, tE=2.0, tB=0.5, tC=0.3, tD=2.0, tG=0.2)
    )
    result = classifier.classify(*around(q, 0.005))
    assert result.candidates == [] and result.confirmed == []
    assert result.tests == {"T1": "E", "T2": "E", "T7": "E", "T8": "E"}
    assert result.stats["weyl"] == 4


def test_paver_decides_what_certificates_cannot(model, classifier, singular_points):
    q = forward_points(model, singular_points)[0]
    q_lo, q_hi = around(q, 0.05)
    no_certificates = {k: -np.inf for k in box_margins(model, q_lo, q_hi)}
    outcome = classifier.run_test("T7", classifier.region(q_lo, q_hi, no_certificates))
    assert outcome.result == "E" and outcome.method in ("propagation", "paver")


def test_a_paver_stopped_by_its_limits_answers_non_empty(model):
    starved = Classifier(model, SIGMA, max_boxes_per_test=2)
    margins = box_margins(model, model.q_lo, model.q_hi)
    outcome = starved.run_test("T7", starved.region(model.q_lo, model.q_hi, margins))
    assert (outcome.result, outcome.method, outcome.x) == ("NE", "paver_limit", None)


ORANGE_DOT = [
    0.4454,
    2.133,
    0.5,
    0.866,
    0.4576,
    0.8892,
    0.5,
    0.866,
    0.9636,
    0.2673,
    -0.5,
    0.866,
    0.9636,
    0.2673,
]


def test_refine_separates_the_classes_meeting_at_a_crossing(model, classifier):
    system = classifier.system("T7+T8")
    start = project(classifier.config, np.array(ORANGE_DOT))
    x = find_point(model, system, spec("T7+T8"), system.initial_box, [start])
    q = x[: model.n_q]
    assert witness(model, q)[0] == ("RI", "RO", "II", "IO")
    # the box around the crossing that the left-kernel form of the forward system gives
    forward = build_system(model, SystemSpec("forward", (Kernel("xi", "L_I", "left"),)))
    solutions = Paver(forward).run(0.1, boxes=forward.box_from_q(*around(q, 0.1))[None]).solutions
    box = next(b for b in solutions if np.all(b[0, : len(q)] <= q) and np.all(q <= b[1, : len(q)]))
    q_lo, q_hi = box[0, : len(q)], box[1, : len(q)]
    whole = classifier.classify(q_lo, q_hi)
    assert set(whole.confirmed) == {("RI", "IO"), ("RO", "II"), ("RI", "RO", "II", "IO")}
    leaves = classifier.refine(q_lo, q_hi, floor=0.05)
    assert {len(r.candidates) for _, _, r in leaves} == {1, 3}
    for lo, hi, r in leaves:
        assert np.all(lo >= q_lo) and np.all(hi <= q_hi)
        assert set(r.confirmed) <= set(r.candidates)
        if len(r.candidates) == 3:
            assert np.all(lo <= q + 1e-9) and np.all(q <= hi + 1e-9)


@pytest.mark.parametrize("test", ["T7", "T8"])
def test_first_newton_step_is_the_expanded_forms_minimal_norm_step(classifier, test):
    """Newton in the free variables takes, from a point that satisfies every definition, the
    step minimal-norm Gauss-Newton on the whole expanded form takes where the linearized
    equations can be met (fewer rows than free variables), and lands on a solution."""
    system = classifier.system(test)
    rng = np.random.default_rng(5)
    x0 = lift(system, system.lo[: system.n_y] + rng.random(system.n_y)
              * (system.hi - system.lo)[: system.n_y])
    expanded = scipy.linalg.lstsq(system.jacobian(x0), -system.residual(x0),
                                  lapack_driver="gelsy")[0]
    step = gauss_newton(system, x0, iterations=1) - x0
    free = system.free
    np.testing.assert_allclose(step[free], expanded[free], rtol=1e-9, atol=1e-12)
    q = project(classifier.config, random_q(np.random.default_rng(3)))
    x = gauss_newton(system, start_point(classifier.model, system, spec(test), q))
    assert np.max(np.abs(system.residual(x))) < 1e-9


@pytest.mark.parametrize("test", ["T7", "T8"])
def test_newton_stops_early_only_where_its_limit_lies_outside_the_box(classifier, test):
    """With a box, Newton gives up on a run converging outside it, and on no other: from
    random starts, every run that without the box lands on a solution inside the box lands on
    the very same point with it, and some runs that land outside stop sooner (another point)."""
    system = classifier.system(test)
    rng = np.random.default_rng(11)
    kept = cut = 0
    for _ in range(80):
        q = project(classifier.config, random_q(rng))
        start = start_point(classifier.model, system, spec(test), q)
        free_run = gauss_newton(system, start)
        if np.max(np.abs(system.residual(free_run))) >= 1e-9:
            continue
        for half, out in [(h, o) for h in (1e-3, 0.05, 0.3) for o in (0.0, 1.0)]:
            offset = rng.uniform(-0.9, 0.9, system.n_q)
            offset[rng.integers(system.n_q)] += out * rng.choice([-1.0, 1.0]) * rng.uniform(
                0.3, 3.0)
            centre = free_run[: system.n_q] + offset * half
            q_box = np.stack([centre - half, centre + half])
            boxed = gauss_newton(system, start, q_box=q_box)
            inside = np.all((free_run[: system.n_q] >= q_box[0] - BOX_TOL)
                            & (free_run[: system.n_q] <= q_box[1] + BOX_TOL))
            if inside:
                np.testing.assert_array_equal(boxed, free_run)
                kept += 1
            elif not np.array_equal(boxed, free_run):
                cut += 1
    assert kept >= 10 and cut >= 10


def test_orient_undoes_a_flipped_kernel_vector(model, classifier):
    """A T7+T8 solution with one xi block negated and re-lifted violates the symmetry-breaking
    inequality; orient flips it back and the point is again a solution inside the box."""
    system = classifier.system("T7+T8")
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(40):
        start = project(classifier.config, random_q(rng))
        x = find_point(model, system, spec("T7+T8"), system.initial_box, [start])
        if x is None:
            continue
        for idx in system.xi_index.values():
            y = x.copy()
            y[idx] = -y[idx]
            y = lift(system, y[: system.n_y])
            back = orient(system, system.initial_box, y)
            assert np.allclose(back, x, atol=1e-12)
            checked += 1
    assert checked >= 2


def test_box_starts_are_in_the_box_and_start_at_the_centre():
    lo, hi = np.zeros(3), np.array([1.0, 2.0, 3.0])
    starts = box_starts(lo, hi, 5)
    assert np.allclose(starts[0], 0.5 * (lo + hi))
    assert all(np.all(s >= lo) and np.all(s <= hi) for s in starts)


def test_initial_candidates_are_the_classes_realisable_for_the_model(classifier):
    assert len(classifier.initial) == 19
    assert set(classifier.initial) < set(CLASSES)
    assert all(removes(t) for t in classifier.schedule)


def test_witnesses_near_a_more_degenerate_point_are_not_trusted(model, classifier):
    q = folded_four_bar()
    assert clear_ranks(witness(model, q)[1])
    near = q.copy()
    near[8:10] = np.cos(np.pi + 1e-6), np.sin(np.pi + 1e-6)
    near = project(classifier.config, near)
    assert np.max(np.abs(near - q)) < 1e-5
    assert not clear_ranks(witness(model, near)[1])


def test_boxes_classified_together_get_their_classification_alone(classifier, singular_points):
    boxes = [around(q, h) for points in singular_points.values() for q in points[:2]
             for h in (0.01, 0.05)]
    together = classifier.classify_many(boxes)
    for (q_lo, q_hi), result in zip(boxes, together, strict=True):
        alone = classifier.classify(q_lo, q_hi)
        assert (result.tests, result.candidates, result.confirmed) == (
            alone.tests, alone.candidates, alone.confirmed)
        assert [w["q"] for w in result.witnesses] == [w["q"] for w in alone.witnesses]


def test_propagation_empties_a_test_only_where_it_has_no_solution(model, classifier,
                                                                  singular_points):
    for cls, points in singular_points.items():
        test = class_test(cls)
        for q in points[:3]:
            outcome = classifier.run_test(test, classifier.region(*around(q, 0.02)))
            assert outcome.result == "NE", (cls, test, outcome.method)
