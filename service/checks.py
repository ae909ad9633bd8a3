"""The submission check of a mechanism (load, compile, roles: solver.run.checked_model), its
outcome kept per mechanism in a bounded LRU keyed by a hash of its canonical JSON, so a
resubmitted mechanism costs a hash instead of a parse and compile; concurrent submissions of a
mechanism not kept yet share one check."""

from __future__ import annotations

import hashlib
import json
import threading
from collections import OrderedDict
from concurrent.futures import Future

from solver.model import MechanismError
from solver.run import checked_model

CHECKS_KEPT = 256
"""Outcomes kept (a name or an error each: a few hundred bytes)."""


def canonical_hash(mechanism: dict) -> str:
    """SHA-256 of the mechanism's canonical JSON (sorted keys, no spaces): equal for equal
    documents, whatever their key order; 1 and 1.0, or true and 1, stay different."""
    text = json.dumps(mechanism, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class MechanismChecks:
    """The outcomes of ``checked_model(mechanism, system)`` for the newest ``size`` distinct
    mechanisms: the mechanism's name, or the MechanismError it raised; thread-safe."""

    def __init__(self, system: str, size: int = CHECKS_KEPT):
        self.system, self.size = system, size
        self._outcomes: OrderedDict[str, str | MechanismError] = OrderedDict()
        self._running: dict[str, Future] = {}  # checks under way, by hash
        self._lock = threading.Lock()
        self.computed = 0  # checks run (not answered from the kept outcomes)

    def cached(self, mechanism: dict) -> tuple[str, str | MechanismError | None]:
        """The mechanism's hash and its kept outcome (None if not kept)."""
        key = canonical_hash(mechanism)
        with self._lock:
            outcome = self._outcomes.get(key)
            if outcome is not None:
                self._outcomes.move_to_end(key)
        return key, outcome

    def compute(self, key: str, mechanism: dict) -> str | MechanismError:
        """The outcome of ``mechanism`` (whose hash is ``key``): kept, or waited for while
        another thread checks it, or else checked here and kept."""
        with self._lock:
            outcome = self._outcomes.get(key)
            running = self._running.get(key)
            if outcome is None and running is None:
                self._running[key] = mine = Future()
        if outcome is not None:
            return outcome
        if running is not None:
            return running.result()
        try:
            outcome = self._checked(mechanism)
        except BaseException as err:
            with self._lock:
                del self._running[key]
            mine.set_exception(err)
            raise
        with self._lock:
            self.computed += 1
            self._outcomes[key] = outcome
            while len(self._outcomes) > self.size:
                self._outcomes.popitem(last=False)
            del self._running[key]
        mine.set_result(outcome)
        return outcome

    def _checked(self, mechanism: dict) -> str | MechanismError:
        """``checked_model``'s outcome: the mechanism's name, or the MechanismError it raised."""
        try:
            return checked_model(mechanism, self.system).mechanism.name
        except MechanismError as err:
            return err
