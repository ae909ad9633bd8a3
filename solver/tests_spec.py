"""The classification tests T1..T8 and their combinations as kernel systems (docs/theory.md §4).

A test is named by its basic parts joined with ``+`` (``"T7+T8"``).  Each basic test is a set of
kernel conditions plus a property ``P_T`` of the configurations where it has a solution, written
on the type set of a class.  A combination joins its parts' equations on the same ``q`` with
separate ``xi`` (renamed ``xi_O_T7`` ...) and its property is the conjunction of its parts'.
If a test is empty over a box, it removes every class whose type set implies its property.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

from solver.classes import CLASSES, Class, table_position
from solver.model import Kernel, Orthogonal, SystemSpec


@dataclass(frozen=True)
class BasicTest:
    """One row of the paper's Table 2: kernel conditions and the property they detect."""

    kernels: tuple[Kernel, ...]
    orthogonal: tuple[Orthogonal, ...]
    holds: Callable[[frozenset[str]], bool]


BASIC: dict[str, BasicTest] = {
    "T1": BasicTest((Kernel("xi_p", "L_P", "right"),), (), lambda t: "RPM" in t),
    "T2": BasicTest((Kernel("xi_L", "L", "left"),), (), lambda t: "IIM" in t),
    "T3": BasicTest(
        (Kernel("xi_O", "L_O", "right"), Kernel("xi_p", "L_P", "right")),
        (Orthogonal("xi_p", "xi_O"),),
        lambda t: {"RI", "RPM"} <= t,
    ),
    "T4": BasicTest(
        (Kernel("xi_I", "L_I", "right"), Kernel("xi_p", "L_P", "right")),
        (Orthogonal("xi_p", "xi_I"),),
        lambda t: {"RO", "RPM"} <= t,
    ),
    "T5": BasicTest(
        (Kernel("xi_I", "L_I", "left"), Kernel("xi_L", "L", "left")),
        (Orthogonal("xi_I", "xi_L"),),
        lambda t: {"II", "IIM"} <= t,
    ),
    "T6": BasicTest(
        (Kernel("xi_O", "L_O", "left"), Kernel("xi_L", "L", "left")),
        (Orthogonal("xi_O", "xi_L"),),
        lambda t: {"IO", "IIM"} <= t,
    ),
    "T7": BasicTest(
        (Kernel("xi_O", "L_O", "right"),), (), lambda t: bool(t & {"RI", "RPM", "IO", "IIM"})
    ),
    "T8": BasicTest(
        (Kernel("xi_I", "L_I", "right"),), (), lambda t: bool(t & {"RO", "RPM", "II", "IIM"})
    ),
}

PAPER_ORDER = ("T1", "T2", "T3", "T4", "T5", "T6", "T7", "T8", "T7+T8")


def parts(test: str) -> tuple[str, ...]:
    """The basic tests a (possibly combined) test is made of."""
    names = tuple(test.split("+"))
    unknown = [p for p in names if p not in BASIC]
    if unknown:
        raise ValueError(f"unknown test part(s) {unknown} in {test!r}")
    return names


def holds(test: str, types: frozenset[str] | set[str]) -> bool:
    """The property ``P_T`` of a test, evaluated on a set of singularity types."""
    types = frozenset(types)
    return all(BASIC[p].holds(types) for p in parts(test))


@cache
def removes(test: str) -> frozenset[Class]:
    """The classes a test eliminates when it is empty: those whose types imply its property."""
    return frozenset(c for c in CLASSES if holds(test, set(c)))


@cache
def spec(test: str) -> SystemSpec:
    """The system of a test (``Phi = 0`` plus its kernel conditions) for ``build_system``."""
    names = parts(test)
    if len(names) == 1:
        basic = BASIC[test]
        return SystemSpec(test, kernels=basic.kernels, orthogonal=basic.orthogonal)
    kernels, orthogonal = [], []
    for p in names:
        kernels += [Kernel(f"{k.name}_{p}", k.matrix, k.side) for k in BASIC[p].kernels]
        orthogonal += [Orthogonal(f"{o.a}_{p}", f"{o.b}_{p}") for o in BASIC[p].orthogonal]
    return SystemSpec(test, kernels=tuple(kernels), orthogonal=tuple(orthogonal))


def class_test(cls: Class) -> str:
    """The class-specific combination: the conjunction of basic tests whose properties ``cls``
    has, with parts implied by the others dropped (cheapest dropped first)."""
    chosen = [p for p in BASIC if BASIC[p].holds(frozenset(cls))]
    target = removes("+".join(chosen))
    for p in list(chosen):
        rest = [q for q in chosen if q != p]
        if rest and removes("+".join(rest)) == target:
            chosen = rest
    return "+".join(chosen)


def default_schedule() -> tuple[str, ...]:
    """The paper's hierarchy, then the class-specific combinations, fewest parts first; a test
    that eliminates the same classes as an earlier one is left out."""
    specific = sorted(
        {class_test(c) for c in CLASSES},
        key=lambda t: (len(parts(t)), min(table_position(c) for c in removes(t))),
    )
    schedule: list[str] = []
    for test in (*PAPER_ORDER, *specific):
        if all(removes(test) != removes(s) for s in schedule):
            schedule.append(test)
    return tuple(schedule)
