"""Words for the abbreviations of a result: the six types, the classes, the tests T1..T8."""

from __future__ import annotations

from collections.abc import Iterable

from solver.classes import TYPES, table_position

TYPE_MEANINGS = {
    "RI": "redundant input — an input speed that moves no output",
    "RO": "redundant output — an output speed possible with the inputs locked",
    "RPM": "redundant passive motion — the passive joints can move with inputs and outputs locked",
    "II": "impossible input — an input speed the mechanism cannot follow",
    "IO": "impossible output — an output speed the mechanism cannot reach",
    "IIM": "increased instantaneous mobility — more velocities than the mobility allows",
}

TEST_MEANINGS = {
    "T1": "L_P xi_p = 0 has a solution (passive columns rank deficient): needed for RPM",
    "T2": "L^T xi_L = 0 has a solution (L rank deficient): needed for IIM",
    "T3": "L_O xi_O = 0 and L_P xi_p = 0 with xi_p orthogonal to xi_O: needed for RI and RPM "
          "together",
    "T4": "L_I xi_I = 0 and L_P xi_p = 0 with xi_p orthogonal to xi_I: needed for RO and RPM "
          "together",
    "T5": "L_I^T xi_I = 0 and L^T xi_L = 0 with xi_I orthogonal to xi_L: needed for II and IIM "
          "together",
    "T6": "L_O^T xi_O = 0 and L^T xi_L = 0 with xi_O orthogonal to xi_L: needed for IO and IIM "
          "together",
    "T7": "L_O xi_O = 0 has a solution: needed for any of RI, RPM, IO, IIM",
    "T8": "L_I xi_I = 0 has a solution: needed for any of RO, RPM, II, IIM",
}

COMBINED_TESTS = ("A test named with '+' (e.g. T7+T8) joins its parts' equations on the same "
                  "configuration with separate kernel vectors: it is needed for all of its parts' "
                  "properties at once.")

OUTCOMES = {
    "E": "empty: no configuration in the box solves the test, so the classes that need it are "
         "removed from the box's candidates",
    "NE": "not empty: a configuration in the box solves the test (up to tolerance)",
}

TERMS = {
    "candidates": "classes the box may hold (not excluded by any empty test)",
    "confirmed": "classes the box provably holds: a witness configuration in the box has "
                 "exactly that class by the numerical ranks of L, L_I, L_O, L_P",
    "witness": "a configuration of the box (values: the mechanism's variables, angles in "
               "radians; q: the cos/sin coordinates) with its singular values",
    "L": "the velocity matrix dPhi/dq, columns ordered outputs | inputs | passives",
    "L_I": "L without the input columns",
    "L_O": "L without the output columns",
    "L_P": "the passive columns of L",
}


def class_label(cls: Iterable[str]) -> str:
    """A class written as in the paper, e.g. ``(RI, IO)``."""
    return "(" + ", ".join(cls) + ")"


def class_entry(cls: Iterable[str]) -> dict:
    """A class's legend entry: its label and each of its types spelled out."""
    types = [t for t in TYPES if t in set(cls)]
    return {
        "class": types,
        "label": class_label(types),
        "types": [f"{t}: {TYPE_MEANINGS[t]}" for t in types],
    }


def class_order(cls: Iterable[str]) -> tuple[int, int]:
    """Sort key of a class: its place in the table of the 21 classes."""
    return table_position(tuple(cls))


def legend(classes: Iterable[Iterable[str]]) -> dict:
    """The legend of a result: the classes that occur in it, the types, tests and terms."""
    present = sorted({tuple(c) for c in classes}, key=class_order)
    return {
        "classes": [class_entry(c) for c in present],
        "types": {t: TYPE_MEANINGS[t] for t in TYPES},
        "tests": {**TEST_MEANINGS, "combined": COMBINED_TESTS},
        "outcomes": OUTCOMES,
        "terms": TERMS,
    }

