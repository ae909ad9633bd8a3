"""Per-process cache of what a job needs to run its tasks: model, pavers, classifier."""

from __future__ import annotations

import json
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property

from solver.classify import Classifier
from solver.model import Model, build_system, compile_mechanism, load_mechanism
from solver.paver import Paver, solve_paver
from solver.run import SPECS, SYSTEMS

SOURCES = SYSTEMS["singular"]
CACHE_SIZE = 4

_cache: OrderedDict[str, JobContext] = OrderedDict()


@dataclass
class JobContext:
    """A job's compiled model, one paver per system, and (built on first use) its classifier."""

    model: Model
    sigma: float
    classify: bool
    pavers: dict[str, Paver] = field(default_factory=dict)

    @cached_property
    def classifier(self) -> Classifier:
        """The job's classifier (expensive: built only when a task has boxes to classify)."""
        return Classifier(self.model, self.sigma)


def build_context(mechanism: dict, sigma: float, classify: bool) -> JobContext:
    """Compile a mechanism and build its systems (raises MechanismError for a bad one)."""
    model = compile_mechanism(load_mechanism(mechanism))
    pavers = {source: solve_paver(build_system(model, SPECS[source]), model) for source in SOURCES}
    return JobContext(model, sigma, classify, pavers)


def remember(job_id: str, context: JobContext) -> JobContext:
    """Keep a job's context for later tasks of the same job (least recently used goes first)."""
    _cache[job_id] = context
    _cache.move_to_end(job_id)
    while len(_cache) > CACHE_SIZE:
        _cache.popitem(last=False)
    return context


def context_for(job_id: str, job: dict[str, str]) -> JobContext:
    """The cached context of a job, built from its stored hash on first use in this process."""
    if job_id in _cache:
        _cache.move_to_end(job_id)
        return _cache[job_id]
    mechanism, sigma = json.loads(job["mechanism"]), float(job["sigma"])
    context = build_context(mechanism, sigma, job["classify"] == "1")
    return remember(job_id, context)
