"""What a result means for its user: its warnings, the exit status, the closing paragraph."""

from __future__ import annotations

from solver.legend import TYPE_MEANINGS, class_label
from solver.model import CONFIG, Model, build_system
from solver.paver import Limits, solve_paver

EXIT_COMPLETE = 0
EXIT_USER_ERROR = 2
EXIT_INCOMPLETE = 3
EXIT_NO_CONFIGURATION = 4
CONFIGURATION_CHECK_SECONDS = 10.0


def finds_configuration(model: Model, sigma: float,
                        seconds: float = CONFIGURATION_CHECK_SECONDS) -> bool | None:
    """Whether the mechanism has a configuration in its ranges (None: undecided in time).

    A stop-at-first-solution paving of the loop equations alone: complete, so ``False`` is a
    proof that no configuration exists.
    """
    paver = solve_paver(build_system(model, CONFIG), model)
    result = paver.run(sigma, None, Limits(first_solution=True, max_seconds=seconds))
    if len(result.solutions):
        return True
    return None if len(result.frontier) else False


def warnings_of(summary: dict, complete: bool, configuration: bool | None) -> list[dict]:
    """The warnings of a result: truncated by a limit, or no configuration in the ranges."""
    warnings = []
    if not complete:
        warnings.append({"code": "truncated", "message": (
            "a limit (--max-boxes or --max-seconds) stopped the run: the boxes found are "
            "correct, but the singularity set may be larger than shown")})
    if configuration is False:
        warnings.append({"code": "no_configuration", "message": (
            "the mechanism has no configuration in the given ranges (it cannot be assembled "
            "there, or the ranges exclude every solution): there is nothing to classify")})
    return warnings


def exit_status(complete: bool, warnings: list[dict]) -> int:
    """The command's exit status for a result: 0 complete, 3 truncated, 4 no configuration."""
    if not complete:
        return EXIT_INCOMPLETE
    if any(w["code"] == "no_configuration" for w in warnings):
        return EXIT_NO_CONFIGURATION
    return EXIT_COMPLETE


def paragraph(name: str, summary: dict, complete: bool, warnings: list[dict],
              seconds: float, configuration: bool | None = None) -> str:
    """A few lines for the terminal: boxes per confirmed class, what is ambiguous, warnings."""
    sources = ", ".join(f"{k} {v}" for k, v in summary["by_source"].items())
    state = "complete" if complete else "INCOMPLETE"
    lines = [f"singmap: {name}: {summary['boxes']} boxes ({sources or 'none'}) in {seconds:.1f} "
             f"s, {state}."]
    if not summary["boxes"] and complete and configuration is not False:
        found = " (the mechanism does assemble there)" if configuration else ""
        lines.append(f"  no singularities in the given ranges{found}.")
    for entry in summary.get("confirmed", ()):
        types = "; ".join(f"{t}: {TYPE_MEANINGS[t]}" for t in entry["class"])
        lines.append(f"  confirmed {class_label(entry['class'])} in {entry['boxes']} boxes "
                     f"({types})")
    several = sum(s["boxes"] for s in summary.get("candidate_sets", ()) if len(s["candidates"]) > 1)
    if several:
        lines.append(f"  ambiguous: {several} boxes keep several possible classes "
                     "(see their 'candidates'; --refine-floor splits them)")
    none = sum(s["boxes"] for s in summary.get("candidate_sets", ()) if not s["candidates"])
    if none:
        lines.append(f"  no singularity: {none} boxes of the cover hold no singular "
                     "configuration (every class excluded by a complete test; the cover "
                     "encloses the set, so some of its boxes, more at coarse sigma, miss it)")
    lines += [f"  warning: {w['message']}" for w in warnings]
    return "\n".join(lines)
